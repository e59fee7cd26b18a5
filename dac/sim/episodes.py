"""A batch of independent fixed-population episodes flown together (stress test, trajectories).

E episodes of N aircraft are one set of E*N aircraft; the candidate pairs are those within an
episode only (enumerated once), so one step of the whole batch is one sensing pass, one CAS
call and one move. An aircraft leaves when it arrives; an episode ends when all its aircraft
have arrived, at its first NMAC (if `stop_at_nmac`), or after `max_steps` steps.

Within a step: the active aircraft sense each other and the CAS decides; all turn and move;
then NMACs (pairs closer than the NMAC radius after the move) and arrivals are checked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dac.core.geometry import wrap_pi
from dac.sim.traffic import Kinematics, decide, observe
from dac.table.mdp import COC


@dataclass
class EpisodeResult:
    """Per-episode outcomes of a batch."""

    nmac: np.ndarray           # (E,) bool: the episode had an NMAC
    nmac_dist: np.ndarray      # (E,) closest separation at the NMAC step (NaN without one)
    min_sep: np.ndarray        # (E,) smallest separation of any pair over the episode
    all_arrived: np.ndarray    # (E,) bool
    steps: np.ndarray          # (E,) steps the episode lasted
    closing_sum: np.ndarray    # (E,) sum over aircraft-steps of cos(heading error to dest)
    aircraft_steps: np.ndarray  # (E,)
    alert_steps: np.ndarray    # (E,)


class EpisodeBatch:
    def __init__(self, kin: Kinematics, xy, heading, dest, speed: float, sensing_range: float,
                 nmac_radius: float, arrival_radius: float, max_steps: int,
                 stop_at_nmac: bool = True, backend: str = "numpy", surveillance=None):
        xy = np.asarray(xy, dtype=float)
        self.E, self.N = xy.shape[:2]
        E, N = self.E, self.N
        self.kin = kin
        self.xy = xy.reshape(E * N, 2).copy()
        self.heading = np.asarray(heading, dtype=float).reshape(E * N).copy()
        self.dest = np.asarray(dest, dtype=float).reshape(E * N, 2).copy()
        self.speed = np.full(E * N, float(speed))
        self.episode = np.repeat(np.arange(E), N)
        self.sensing_range = float(sensing_range)
        self.nmac_radius = float(nmac_radius)
        self.arrival_radius = float(arrival_radius)
        self.max_steps = int(max_steps)
        self.stop_at_nmac = stop_at_nmac
        self.backend = backend   # of `observe` (the same arrays either way)
        # imperfect reports (a dac.sim.surveillance.Surveillance), None: exact sensing
        self.surveillance = surveillance
        a, b = np.triu_indices(N, k=1)
        base = (np.arange(E) * N)[:, None]
        self.pairs = np.stack([(base + a).ravel(), (base + b).ravel()], axis=1)
        self.pair_episode = self.pairs[:, 0] // N
        self.arrived = np.zeros(E * N, dtype=bool)
        self.done = np.zeros(E, dtype=bool)
        self.prev_dist = np.hypot(*(self.dest - self.xy).T)
        self.t = 0
        self.res = EpisodeResult(
            nmac=np.zeros(E, bool), nmac_dist=np.full(E, np.nan), min_sep=np.full(E, np.inf),
            all_arrived=np.zeros(E, bool), steps=np.zeros(E, np.int64),
            closing_sum=np.zeros(E), aircraft_steps=np.zeros(E, np.int64),
            alert_steps=np.zeros(E, np.int64))
        self.last_advisory = np.full(E * N, -1, dtype=np.int64)

    @property
    def active(self) -> np.ndarray:
        return ~self.arrived & ~self.done[self.episode]

    def _pair_dist(self, pairs) -> np.ndarray:
        d = self.xy[pairs[:, 1]] - self.xy[pairs[:, 0]]
        return np.hypot(d[:, 0], d[:, 1])

    def step(self, cas) -> None:
        kin, res = self.kin, self.res
        active = self.active
        act = np.flatnonzero(active)
        live = active[self.pairs[:, 0]] & active[self.pairs[:, 1]]
        pairs = self.pairs[live]
        inv = np.full(self.xy.shape[0], -1, dtype=np.int64)
        inv[act] = np.arange(act.size)
        sensed = pairs[self._pair_dist(pairs) <= self.sensing_range]
        xy, heading, dest = self.xy[act], self.heading[act], self.dest[act]
        if self.surveillance is None:
            obs = observe(xy, heading, self.speed[act], dest, inv[sensed],
                          prev_dist=self.prev_dist[act], ids=act, backend=self.backend)
        else:
            obs = self.surveillance.observe(xy, heading, self.speed[act], dest,
                                            self.prev_dist[act], act, candidates=inv[pairs])
        advisory, turn_rate = decide(cas, obs)
        self.last_advisory[:] = -1
        self.last_advisory[act] = advisory
        dist_now = obs.dest_dist
        new_heading = kin.new_headings(xy, heading, dest, advisory, turn_rate)
        to_dest = np.arctan2(dest[:, 1] - xy[:, 1], dest[:, 0] - xy[:, 0])
        ep = self.episode[act]
        res.closing_sum += np.bincount(ep, np.cos(wrap_pi(new_heading - to_dest)),
                                       minlength=self.E)
        res.aircraft_steps += np.bincount(ep, minlength=self.E)
        res.alert_steps += np.bincount(ep, advisory != COC, minlength=self.E).astype(np.int64)
        self.heading[act] = new_heading
        self.xy[act] = kin.move(xy, new_heading, self.speed[act])
        self.prev_dist[act] = dist_now
        self.t += 1
        running = ~self.done
        res.steps[running] = self.t
        # separations after the move
        d = self._pair_dist(pairs)
        ep_min = np.full(self.E, np.inf)
        np.minimum.at(ep_min, self.pair_episode[live], d)
        res.min_sep = np.minimum(res.min_sep, ep_min)
        new_nmac = running & ~res.nmac & (ep_min < self.nmac_radius)
        res.nmac_dist[new_nmac] = ep_min[new_nmac]
        res.nmac |= new_nmac
        # arrivals
        arrived_now = np.hypot(*(self.dest[act] - self.xy[act]).T) < self.arrival_radius
        self.arrived[act[arrived_now]] = True
        all_in = np.bincount(self.episode[~self.arrived], minlength=self.E) == 0
        res.all_arrived |= all_in & running
        end = all_in | (self.t >= self.max_steps)
        if self.stop_at_nmac:
            end |= new_nmac
        self.done |= end & running

    def run(self, cas, record=None) -> EpisodeResult:
        """Step until every episode has ended; `record(batch)` is called after each step."""
        while not self.done.all():
            self.step(cas)
            if record is not None:
                record(self)
        return self.res
