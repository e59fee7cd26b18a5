"""Training the deep correction in the airspace it flies (`correction.env=airspace`).

The paper trains one ownship among 1-8 scripted intruders on a ring (`dac.correction.env`)
and flies the network in an airspace where hundreds of aircraft run it at once. Here the
training environment is the airspace simulator itself (`dac.sim.airspace`: its traffic,
kinematics, sensing and arrivals): every airborne aircraft is a learner flying the one
network being trained (parameter sharing), and every aircraft-step is a transition of the one
replay buffer, rewarded per aircraft by the ring's reward terms (`correction_reward`).

An episode is a window of airspace time (`window_s`) at a take-off rate drawn uniformly from
`rate`, after a warm-up (`warmup_s`) flown by the table alone (argmax Q_lo over the encoded
intruders, COC when clear: the corrected CAS at w_c = 0) so that the density is the rate's.
A flight's episode runs from the window's start (or its take-off) to its arrival
(terminated) or the window's end (truncated, bootstrapped).

The step keeps the simulator's order: every aircraft decides from the same observation, all
move, arrivals are found, the next step's flights take off, then everyone is observed once.
A flight that has just arrived is still observed as an ownship (its reward and final state)
but is no longer an intruder of anyone. `AirspaceBatch` has the interface the DQN loop uses
(`obs`, `q_lo`, `step`, `next_obs`, `next_q_lo`, `reset`), with a number of rows (airborne
aircraft) that changes from step to step.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from omegaconf import OmegaConf

from dac.cas.encoding import destination_features, slot_q_lo
from dac.core.config import require
from dac.correction.env import EnvParams, correction_reward
from dac.sim.airspace import Airspace
from dac.sim.traffic import observe, sense_pairs
from dac.table.mdp import COC


class AirspaceBatch:
    """The airspace as a batch of learners, one row per airborne aircraft (in the order of
    the simulator's arrays)."""

    def __init__(self, cfg, table, rng: np.random.Generator):
        e = cfg.correction.env
        require(str(e.kind) == "airspace", "correction.env.kind", "must be airspace here",
                e.kind)
        lo, hi = float(e.rate.min), float(e.rate.max)
        require(0.0 < lo <= hi, "correction.env.rate", "needs 0 < min <= max", dict(e.rate))
        self.rate_range = (lo, hi)
        dt = float(cfg.sim.dt)
        self.warmup_steps = int(round(float(e.warmup_s) / dt))
        self.window_steps = int(round(float(e.window_s) / dt))
        require(self.window_steps >= 1, "correction.env.window_s",
                f"must be at least one step ({dt:g} s)", e.window_s)
        # the reward's arrival flag at the simulator's arrival radius (flights leave there)
        self.p = replace(EnvParams.from_config(cfg), arrival_radius=float(cfg.sim.arrival_radius))
        self.cfg = cfg
        self.table = table
        self.rng = rng
        self.backend = str(cfg.get("backend", "numba"))
        self.episode = 0
        self.air: Airspace | None = None
        self.window_t = 0

    # -- episodes --------------------------------------------------------------------------
    def reset(self, mask: np.ndarray | None = None) -> None:
        """A new airspace episode: at the start (`mask` None) and once the window is over
        (the DQN loop calls this with the flights whose episodes ended; a flight's arrival
        alone starts nothing)."""
        if mask is not None and self.air is not None and self.window_t < self.window_steps:
            return
        rate = float(self.rng.uniform(*self.rate_range))
        seed = int(self.rng.integers(0, 2**31 - 1))
        cfg = OmegaConf.merge(self.cfg, {"rate": rate, "seed": seed, "sim": {
            "duration_s": (self.warmup_steps + self.window_steps + 1) * float(self.cfg.sim.dt)}})
        self.rate, self.seed = rate, seed
        self.start(Airspace(cfg, cas=None), self.warmup_steps)

    def start(self, air: Airspace, warmup_steps: int = 0) -> None:
        """Begin an episode in the airspace `air` (its first flights take off now), after
        `warmup_steps` flown by the table alone (nothing recorded)."""
        self.air = air
        self.episode += 1
        self.window_t = 0
        air._take_off()
        self._observe(arrived=np.zeros(air.n, dtype=bool))
        for _ in range(warmup_steps):
            warm = np.where(self.present.any(axis=1), np.argmax(self.q_lo, axis=1), COC)
            self._advance(warm)
        n = air.n
        self.ep_return = np.zeros(n)
        self.ep_len = np.zeros(n, dtype=np.int64)
        self.ep_nmac = np.zeros(n, dtype=np.int64)
        self.ep_alerts = np.zeros(n, dtype=np.int64)

    # -- observation -----------------------------------------------------------------------
    def _observe(self, arrived: np.ndarray) -> None:
        """Network input, Q_lo, slots and destination features of every aircraft now, the
        flights in `arrived` seen by nobody."""
        a = self.air
        n = a.n
        speed = np.full(n, a.speed)
        pairs = sense_pairs(a.xy, a.sensing_range)
        i, j = pairs[:, 0], pairs[:, 1]
        directed = np.concatenate([pairs[~arrived[j]], pairs[~arrived[i]][:, ::-1]])
        obs = observe(a.xy, a.heading, speed, a.dest, directed, prev_dist=a.prev_dist,
                      ids=a.ids, both_directions=False, backend=self.backend)
        self.dest_feat = destination_features(a.xy, a.heading, a.dest, a.prev_dist)
        self.obs, self.slots, self.present = self.p.encoder.encode(obs.states, obs.own, n,
                                                                   self.dest_feat)
        self.q_lo = slot_q_lo(self.table, self.slots, self.present)
        self._pairs, self._xy_before_drop = pairs, a.xy

    # -- dynamics ----------------------------------------------------------------------------
    def _advance(self, actions: np.ndarray) -> tuple[int, np.ndarray]:
        """Move every aircraft with `actions`, take off the next step's flights, observe
        everyone, drop the arrived. Returns (rows before the take-offs, arrived mask of
        them); `obs`, `q_lo`, ... hold every row (arrived included) until `_drop`."""
        a, kin = self.air, self.air.kin
        n_old = a.n
        dest = a.dest
        dist_now = np.hypot(*(dest - a.xy).T)
        a.heading = kin.new_headings(a.xy, a.heading, dest, actions)
        a.xy = kin.move(a.xy, a.heading, np.full(n_old, a.speed))
        a.flown = a.flown + a.speed * kin.dt
        a.prev_dist = dist_now
        arrived = np.hypot(*(dest - a.xy).T) < a.arrival_radius
        a.t += 1
        a._take_off()
        self._observe(np.concatenate([arrived, np.zeros(a.n - n_old, dtype=bool)]))
        keep = np.concatenate([~arrived, np.ones(a.n - n_old, dtype=bool)])
        self._drop(keep)
        return n_old, arrived

    def _drop(self, keep: np.ndarray) -> None:
        """Keep the rows of `keep` (the flights still airborne), remembering every row's
        observation first (`next_obs`, `next_q_lo`)."""
        self.all_obs, self.all_q_lo = self.obs, self.q_lo
        self.all_slots, self.all_present = self.slots, self.present
        self.all_dest = self.dest_feat
        a = self.air
        a.ids, a.xy, a.heading = a.ids[keep], a.xy[keep], a.heading[keep]
        a.flown, a.prev_dist = a.flown[keep], a.prev_dist[keep]
        self.obs, self.q_lo = self.obs[keep], self.q_lo[keep]
        self.slots, self.present = self.slots[keep], self.present[keep]
        self.dest_feat = self.dest_feat[keep]

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Every airborne aircraft flies its action (one per row of `obs`); returns, per row,
        (reward, terminated, truncated, info) as `TrafficBatch.step` does. Afterwards
        `next_obs`, `next_q_lo` hold those rows' next states and `obs`, `q_lo` the rows of
        the aircraft airborne now (the survivors, in order, then the new take-offs)."""
        a = np.asarray(actions, dtype=np.int64).reshape(-1)
        require(a.shape[0] == self.obs.shape[0], "actions",
                f"one per airborne aircraft ({self.obs.shape[0]})", a.shape[0])
        n_old, arrived = self._advance(a)
        self.window_t += 1
        reward, _ = correction_reward(self.p, a, self.all_slots[:n_old],
                                      self.all_present[:n_old], self.all_dest[:n_old])
        self.next_obs, self.next_q_lo = self.all_obs[:n_old], self.all_q_lo[:n_old]
        # NMAC pair-steps of each flight after the move (both ends of a close pair)
        xy = self._xy_before_drop
        close = self._pairs[np.hypot(*(xy[self._pairs[:, 1]] - xy[self._pairs[:, 0]]).T)
                            < self.p.rho_nmac]
        nmac = np.bincount(close.ravel(), minlength=len(xy))[:n_old]
        terminated = arrived
        truncated = ~arrived & (self.window_t >= self.window_steps)
        alert = a != COC
        self.ep_return += reward
        self.ep_len += 1
        self.ep_nmac += nmac
        self.ep_alerts += alert
        done = terminated | truncated
        info = {"nmac": nmac, "arrived": arrived, "alert": alert, "_episode": done,
                "window_end": self.window_t >= self.window_steps,
                "episode": {"r": self.ep_return[done].copy(), "l": self.ep_len[done].copy(),
                            "nmac": self.ep_nmac[done].copy(),
                            "alerts": self.ep_alerts[done].copy(),
                            "arrived": arrived[done].copy()}}
        new = self.obs.shape[0] - int((~arrived).sum())
        keep = ~arrived
        self.ep_return = np.concatenate([self.ep_return[keep], np.zeros(new)])
        self.ep_len = np.concatenate([self.ep_len[keep], np.zeros(new, dtype=np.int64)])
        self.ep_nmac = np.concatenate([self.ep_nmac[keep], np.zeros(new, dtype=np.int64)])
        self.ep_alerts = np.concatenate([self.ep_alerts[keep], np.zeros(new, dtype=np.int64)])
        return reward, terminated, truncated, info

    # -- checkpointing: everything but the (shared, rebuildable) Q table ---------------------
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["table"] = None
        return state
