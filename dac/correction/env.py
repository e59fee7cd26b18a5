"""Training environment of the deep correction (paper "State Transition through Simulation").

One learning ownship flies from the origin to a destination `dest_range` away in a random
direction (it starts pointing at it). Intruders appear on a ring of radius `ring_radius`
around the ownship, at a bearing (relative to the ownship heading) drawn from the encounter
bearing distribution, and head for another point of the ring (spawn angle + U(45, 315) deg)
with N(0, 20 deg) heading noise. They fly VICAS against their most threatening neighbour
(lowest max-Q among the ownship and the other intruders within sensing range), their
advisory drawn through a softmax over its Q row, and leave when beyond the ring or at their
goal; a per-episode target number of live intruders is kept by spawning replacements.
The episode ends on arrival (terminated) or after `max_steps` (truncated).

`TrafficBatch` steps many independent environments at once (structure of arrays, one numpy
pass, one Q-table lookup for all pairs); `CorrectionEnv` is the single-environment
Gymnasium wrapper (`reset(seed=...) -> (obs, info)`, 5-tuple `step`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np

from dac.cas.encoding import (
    DEST_DIM,
    N_SLOTS,
    SLOT_DIM,
    Encoder,
    destination_features,
    slot_q_lo,
)
from dac.core.config import require
from dac.core.geometry import relative_state, wrap_2pi
from dac.sim.traffic import Kinematics
from dac.table.mdp import COC, N_ACTIONS, PairwiseModel


@dataclass(frozen=True)
class EnvParams:
    """Numbers of the training environment (from `cfg.correction`, `cfg.sim`, `cfg.mdp`).

    The dynamics are the simulator's (`kinematics`: advisory turn rates and the COC steering
    law) and the reward's closeness, NMAC and manoeuvre terms are the pairwise MDP's
    (`reward_model`, a `PairwiseModel` with the correction's weights), divided by the MDP's
    own normaliser; the correction adds only its destination terms.
    """

    encoder: Encoder
    kinematics: Kinematics
    reward_model: PairwiseModel       # the MDP's model with cfg.correction.reward's weights
    normaliser: float                 # the MDP's pairwise reward normaliser (cfg.mdp.reward)
    own_speed: float
    dest_range: float
    arrival_radius: float
    max_steps: int
    ring_radius: float
    intruder_speed: tuple[float, float]
    goal_offset: tuple[float, float]   # rad
    heading_noise: float               # rad
    intruder_arrival_radius: float
    n_intruders: tuple[int, int]
    softmax: bool
    temperature: float
    bearing_centres: np.ndarray        # (30,) rad
    bearing_probs: np.ndarray          # (30,)
    # the correction's own reward terms
    w_deviation: float
    w_digression: float
    w_dest: float

    @property
    def sensing_range(self) -> float:
        return self.encoder.sensing_range

    @property
    def obs_dim(self) -> int:
        """Length of the network input (`Encoder.obs_dim`)."""
        return self.encoder.obs_dim

    @property
    def dt(self) -> float:
        return self.kinematics.dt

    @property
    def rho_nmac(self) -> float:
        return self.reward_model.rho_nmac

    @classmethod
    def from_config(cls, cfg) -> EnvParams:
        c, e, r = cfg.correction, cfg.correction.env, cfg.correction.reward
        mdp_model = PairwiseModel.from_config(cfg.mdp, float(cfg.mdp.grid.rho.max))
        reward_model = replace(mdp_model, w_conflict=float(r.w_conflict), w_a=float(r.w_a),
                               w_nmac=float(r.w_nmac), w_rho=float(r.w_rho),
                               rho_nmac=float(r.rho_nmac))
        half = np.asarray(e.bearing_probs_half, dtype=float)
        require(half.ndim == 1 and half.size > 0 and np.all(half >= 0),
                "correction.env.bearing_probs_half", "must be non-negative numbers",
                list(e.bearing_probs_half))
        probs = np.concatenate([half, half[::-1]])
        probs = probs / probs.sum()
        width = np.deg2rad(float(e.bearing_bin_deg))
        require(abs(width * probs.size - 2 * np.pi) < 1e-6, "correction.env.bearing_bin_deg",
                f"bins must cover 360 deg ({probs.size} bins)", e.bearing_bin_deg)
        centres = width * (np.arange(probs.size) + 0.5)
        n_min, n_max = int(e.n_intruders.min), int(e.n_intruders.max)
        require(0 <= n_min <= n_max, "correction.env.n_intruders",
                "needs 0 <= min <= max", dict(e.n_intruders))
        require(float(e.ring_radius) > float(c.sensing_range), "correction.env.ring_radius",
                "must exceed correction.sensing_range (intruders enter from outside)",
                e.ring_radius)
        require(e.intruder_policy in ("softmax", "greedy"), "correction.env.intruder_policy",
                "must be softmax or greedy", e.intruder_policy)
        return cls(
            encoder=Encoder.from_config(c), kinematics=Kinematics.from_config(cfg),
            reward_model=reward_model, normaliser=mdp_model.normaliser,
            own_speed=float(e.own_speed), dest_range=float(e.dest_range),
            arrival_radius=float(e.arrival_radius), max_steps=int(e.max_steps),
            ring_radius=float(e.ring_radius),
            intruder_speed=(float(e.intruder_speed.min), float(e.intruder_speed.max)),
            goal_offset=(np.deg2rad(float(e.goal_offset_deg.min)),
                         np.deg2rad(float(e.goal_offset_deg.max))),
            heading_noise=np.deg2rad(float(e.heading_noise_deg)),
            intruder_arrival_radius=float(e.intruder_arrival_radius),
            n_intruders=(n_min, n_max), softmax=e.intruder_policy == "softmax",
            temperature=float(e.softmax_temperature),
            bearing_centres=centres, bearing_probs=probs,
            w_deviation=float(r.w_deviation), w_digression=float(r.w_digression),
            w_dest=float(r.w_dest),
        )


def correction_reward(params: EnvParams, actions: np.ndarray, slots: np.ndarray,
                      present: np.ndarray, dest_features: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Normalised correction reward (E,) and arrival flags (E,) after one step.

    The pairwise MDP's manoeuvre penalty of the action, plus its closeness and NMAC terms
    averaged over the 4 slots (empty slots add nothing), plus the correction's own terms:
    - w_deviation |heading error, deg| - w_digression (distance - previous distance, m)
    + w_dest 1{arrived}; all divided by the MDP's normaliser.
    """
    p, m = params, params.reward_model
    # the attention encoding's K slots are the K nearest, nearest first: its first 4 are the
    # closest encoding's 4 slots, so its reward is the closest encoding's on the same state
    # (the reward's meaning does not change with the encoder; tests/test_attention.py)
    slots, present = slots[:, :N_SLOTS], present[:, :N_SLOTS]
    r = -m.action_penalty()[np.asarray(actions, dtype=np.int64)]
    close = np.where(present, m.closeness(slots[..., 0]), 0.0)
    r = r - close.sum(axis=1) / N_SLOTS
    err, dist, prev = np.asarray(dest_features, dtype=float).T
    arrived = dist < p.arrival_radius
    r = r - p.w_deviation * np.abs(np.rad2deg(err)) - p.w_digression * (dist - prev)
    r = r + p.w_dest * arrived
    return r / p.normaliser, arrived


class TrafficBatch:
    """`n_envs` independent training environments stepped together (structure of arrays)."""

    def __init__(self, params: EnvParams, table, n_envs: int, rng: np.random.Generator):
        self.p = params
        self.table = table
        self.E = int(n_envs)
        self.K = max(params.n_intruders[1], 1)
        self.rng = rng
        E, K = self.E, self.K
        self.own_xy = np.zeros((E, 2))
        self.own_h = np.zeros(E)
        self.dest = np.zeros((E, 2))
        self.prev_dist = np.zeros(E)
        self.t = np.zeros(E, dtype=np.int64)
        # running statistics of each environment's current episode (returned on its end)
        self.ep_return = np.zeros(E)
        self.ep_nmac = np.zeros(E, dtype=np.int64)
        self.ep_alerts = np.zeros(E, dtype=np.int64)
        self.target_n = np.zeros(E, dtype=np.int64)
        self.int_xy = np.zeros((E, K, 2))
        self.int_h = np.zeros((E, K))
        self.int_v = np.zeros((E, K))
        self.int_goal = np.zeros((E, K, 2))
        self.alive = np.zeros((E, K), dtype=bool)
        enc = params.encoder
        self.obs = np.zeros((E, enc.obs_dim), dtype=np.float32)
        self.q_lo = np.zeros((E, N_ACTIONS))
        self.slots = np.zeros((E, enc.n_slots, SLOT_DIM))
        self.present = np.zeros((E, enc.n_slots), dtype=bool)
        self.dest_feat = np.zeros((E, DEST_DIM))

    # -- episode start -------------------------------------------------------------------
    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start new episodes in the environments of `mask` (all if None); re-observe."""
        idx = np.arange(self.E) if mask is None else np.flatnonzero(mask)
        if idx.size:
            n = idx.size
            angle = self.rng.uniform(0.0, 2 * np.pi, n)
            self.own_xy[idx] = 0.0
            self.own_h[idx] = wrap_2pi(angle)
            self.dest[idx] = self.p.dest_range * np.column_stack([np.cos(angle), np.sin(angle)])
            self.prev_dist[idx] = self.p.dest_range
            self.t[idx] = 0
            self.ep_return[idx] = 0.0
            self.ep_nmac[idx] = 0
            self.ep_alerts[idx] = 0
            lo, hi = self.p.n_intruders
            self.target_n[idx] = self.rng.integers(lo, hi + 1, n)
            self.alive[idx] = False
            self._spawn()
        self._observe()

    def _spawn(self) -> None:
        """Fill dead intruder slots up to each environment's target count."""
        dead = ~self.alive
        need = self.target_n - self.alive.sum(axis=1)
        rank = np.cumsum(dead, axis=1) - 1
        spawn = dead & (rank < need[:, None])
        e, k = np.nonzero(spawn)
        n = e.size
        if n == 0:
            return
        p, rng = self.p, self.rng
        bin_ = rng.choice(p.bearing_centres.size, size=n, p=p.bearing_probs)
        bearing = p.bearing_centres[bin_]
        spawn_angle = self.own_h[e] + bearing
        goal_angle = spawn_angle + rng.uniform(p.goal_offset[0], p.goal_offset[1], n)
        centre = self.own_xy[e]
        start = centre + p.ring_radius * np.column_stack([np.cos(spawn_angle),
                                                          np.sin(spawn_angle)])
        goal = centre + p.ring_radius * np.column_stack([np.cos(goal_angle), np.sin(goal_angle)])
        d = goal - start
        heading = np.arctan2(d[:, 1], d[:, 0]) + rng.normal(0.0, p.heading_noise, n)
        self.int_xy[e, k] = start
        self.int_goal[e, k] = goal
        self.int_h[e, k] = wrap_2pi(heading)
        self.int_v[e, k] = rng.uniform(p.intruder_speed[0], p.intruder_speed[1], n)
        self.alive[e, k] = True

    # -- observation ---------------------------------------------------------------------
    def ego_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Pairwise states (m, 5) of the ownship against its live intruders, and the env index."""
        e, k = np.nonzero(self.alive)
        states = relative_state(self.own_xy[e], self.own_h[e], self.p.own_speed,
                                self.int_xy[e, k], self.int_h[e, k], self.int_v[e, k])
        return states, e

    def _observe(self) -> None:
        states, owner = self.ego_pairs()
        self.dest_feat = destination_features(self.own_xy, self.own_h, self.dest, self.prev_dist)
        self.obs, self.slots, self.present = self.p.encoder.encode(states, owner, self.E,
                                                                   self.dest_feat)
        self.q_lo = slot_q_lo(self.table, self.slots, self.present)

    # -- intruder policy -----------------------------------------------------------------
    def intruder_advisories(self) -> np.ndarray:
        """(E, K) advisory of every intruder: VICAS against its most threatening neighbour."""
        E, K, p = self.E, self.K, self.p
        adv = np.full((E, K), COC, dtype=np.int64)
        xy = np.concatenate([self.int_xy, self.own_xy[:, None]], axis=1)     # (E, K+1, 2)
        h = np.concatenate([self.int_h, self.own_h[:, None]], axis=1)
        v = np.concatenate([self.int_v, np.full((E, 1), p.own_speed)], axis=1)
        live = np.concatenate([self.alive, np.ones((E, 1), dtype=bool)], axis=1)
        diff = xy[:, None, :, :] - xy[:, :K, None, :]                          # (E, K, K+1, 2)
        dist2 = np.einsum("ekjd,ekjd->ekj", diff, diff)
        valid = (self.alive[:, :, None] & live[:, None, :]
                 & (dist2 <= p.sensing_range**2))
        valid[:, np.arange(K), np.arange(K)] = False
        e, i, j = np.nonzero(valid)
        if e.size == 0:
            return adv
        states = relative_state(xy[e, i], h[e, i], v[e, i], xy[e, j], h[e, j], v[e, j])
        q = self.table.q_values(states)
        threat = q.max(axis=1)
        owner = e * K + i
        order = np.lexsort((threat, owner))
        first = np.ones(order.size, dtype=bool)
        first[1:] = owner[order][1:] != owner[order][:-1]
        pick = order[first]
        rows = q[pick]
        if p.softmax:
            z = (rows - rows.max(axis=1, keepdims=True)) / p.temperature
            prob = np.exp(z)
            cdf = np.cumsum(prob, axis=1)
            u = self.rng.random(rows.shape[0]) * cdf[:, -1]
            choice = np.minimum((cdf < u[:, None]).sum(axis=1), N_ACTIONS - 1)
        else:
            choice = np.argmax(rows, axis=1)
        adv[e[pick], i[pick]] = choice
        return adv

    # -- dynamics ------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Advance every environment one step with the ownship `actions` (E,).

        Returns (reward, terminated, truncated, info); afterwards `obs`, `q_lo` hold the new
        observation (environments are not reset here: call `reset(done)`). `info["episode"]`
        holds return, length, NMACs, alerts and arrival of the episodes ending now (the
        environments of `info["_episode"]`, in index order).
        """
        p = self.p
        a = np.asarray(actions, dtype=np.int64).reshape(self.E)
        int_adv = self.intruder_advisories()
        # every aircraft decides from the same observation, then all move (the simulator's
        # kinematics: advisory turn rates, COC steering to the destination or goal)
        kin, E, K = p.kinematics, self.E, self.K
        self.own_h = kin.new_headings(self.own_xy, self.own_h, self.dest, a)
        self.own_xy = kin.move(self.own_xy, self.own_h, np.full(E, p.own_speed))
        flat_xy = self.int_xy.reshape(E * K, 2)
        new_h = kin.new_headings(flat_xy, self.int_h.ravel(), self.int_goal.reshape(E * K, 2),
                                 int_adv.ravel())
        new_xy = kin.move(flat_xy, new_h, self.int_v.ravel()).reshape(E, K, 2)
        self.int_h = np.where(self.alive, new_h.reshape(E, K), self.int_h)
        self.int_xy = np.where(self.alive[..., None], new_xy, self.int_xy)
        self.t += 1

        # NMAC count: every live intruder closer than rho_nmac (pair-steps)
        rel = self.int_xy - self.own_xy[:, None]
        dist = np.hypot(rel[..., 0], rel[..., 1])
        nmac = (self.alive & (dist < p.rho_nmac)).sum(axis=1)

        self.prev_dist = self.dest_feat[:, 1].copy()
        self._observe_after_move(dist)
        reward, arrived = self._reward(a)
        terminated = arrived
        truncated = ~terminated & (self.t >= p.max_steps)
        alert = a != COC
        self.ep_return += reward
        self.ep_nmac += nmac
        self.ep_alerts += alert
        done = terminated | truncated
        # statistics of the episodes that ended at this step (Gymnasium's
        # RecordEpisodeStatistics: "episode" plus its "_episode" mask)
        info = {"nmac": nmac, "arrived": arrived, "alert": alert, "_episode": done,
                "episode": {"r": self.ep_return[done].copy(), "l": self.t[done].copy(),
                            "nmac": self.ep_nmac[done].copy(),
                            "alerts": self.ep_alerts[done].copy(),
                            "arrived": arrived[done].copy()}}
        return reward, terminated, truncated, info

    # the next states of the rows just stepped: each environment's own (before any reset)
    @property
    def next_obs(self) -> np.ndarray:
        return self.obs

    @property
    def next_q_lo(self) -> np.ndarray:
        return self.q_lo

    # -- checkpointing: everything but the (shared, rebuildable) Q table -----------------
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["table"] = None
        return state

    def _observe_after_move(self, dist: np.ndarray) -> None:
        # intruders leave when beyond the ring or at their goal; replacements appear
        g = self.int_goal - self.int_xy
        at_goal = np.hypot(g[..., 0], g[..., 1]) < self.p.intruder_arrival_radius
        self.alive &= ~((dist > self.p.ring_radius) | at_goal)
        self._spawn()
        self._observe()

    def _reward(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return correction_reward(self.p, a, self.slots, self.present, self.dest_feat)


class CorrectionEnv(gym.Env):
    """Gymnasium view of one training environment (observation: the network input,
    `Encoder.obs_dim` values: 23 for the paper's encodings).

    `info["q_lo"]` carries the max-min low-fidelity Q row (6,) of the observation and
    `info["nmac"]` the number of intruders within the NMAC radius after the step.
    """

    metadata = {"render_modes": []}

    def __init__(self, params: EnvParams, table):
        super().__init__()
        self.params = params
        self.table = table
        enc = params.encoder
        v_max = max(params.own_speed, params.intruder_speed[1])
        slot_hi = [enc.sensing_range / enc.rho_scale, 1.0, 1.0, v_max / enc.speed_scale,
                   v_max / enc.speed_scale]
        d_hi = (params.dest_range + params.max_steps * params.own_speed * params.dt
                + params.arrival_radius) / enc.dest_scale
        k, flags = enc.n_slots, [1.0] * enc.n_slots if enc.has_flags else []
        low = np.array([0.0] * (k * SLOT_DIM + len(flags)) + [-1.0, 0.0, 0.0], dtype=np.float32)
        high = np.array(slot_hi * k + flags + [1.0, d_hi, d_hi], dtype=np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        self._batch: TrafficBatch | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._batch = TrafficBatch(self.params, self.table, 1, self.np_random)
        self._batch.reset()
        return self._batch.obs[0].copy(), {"q_lo": self._batch.q_lo[0].copy()}

    def step(self, action):
        b = self._batch
        reward, terminated, truncated, info = b.step(np.array([int(action)]))
        out_info = {"q_lo": b.q_lo[0].copy(), "nmac": int(info["nmac"][0]),
                    "arrived": bool(info["arrived"][0])}
        return (b.obs[0].copy(), float(reward[0]), bool(terminated[0]), bool(truncated[0]),
                out_info)


def make_env(cfg, table) -> CorrectionEnv:
    """The Gymnasium training environment of a composed config."""
    return CorrectionEnv(EnvParams.from_config(cfg), table)
