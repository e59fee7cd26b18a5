"""What an airspace run records beside its tallies: locked pairs and a per-run time series.

`Recorder.step(sim, advisory, nearest, dist_before, dist_after, arrival_radius)` is called
once per `Airspace.step`, after
every aircraft has moved and before the arrived ones are removed.

Locked pair (conf/sim/airspace.yaml `locks`): two aircraft that are each other's nearest
sensed intruder, both flying an advisory (non-COC), both farther from their destinations
after the step than before it, over a run of steps lasting longer than `sim.locks.min_s`
seconds, from its first such step to its last, with gaps of at most `sim.locks.gap_s`
seconds (steps without the condition: the table's advisories flicker between an advisory
and COC) inside it. Per run (`summary()`): `locked_pairs` (such episodes; one
pair locked twice counts twice), `locked_mean_s` (their mean duration, s; NaN if none),
`locked_excess_frac` (the route excess flown during those episodes over the run's route
excess). Route excess of an aircraft-step: distance flown minus the progress made towards
the destination (speed x dt - (distance before - distance after), m); summed over a flight
it is its flown length minus its straight-line progress. A pair's excess is its two
aircraft's. Episodes still running at the end of the run are counted with the length they
had.

Time series (`sim.timeseries.every_s`, 0 = off): at the end of every `every_s` seconds, one
row of `SERIES_COLUMNS`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from dac.core.config import require
from dac.sim.metrics import pair_keys
from dac.table.mdp import COC

SERIES_COLUMNS = ("time_s", "airborne", "takeoffs", "arrivals", "alerting",
                  "nmac_pair_steps", "locked_pairs", "mean_dest_dist_m")
LOCK_COLUMNS = ("locked_pairs", "locked_mean_s", "locked_excess_frac")


def validate(sim) -> None:
    require(sim.locks.min_s >= 0, "sim.locks.min_s", "must be >= 0 (seconds)", sim.locks.min_s)
    require(sim.locks.gap_s >= 0, "sim.locks.gap_s", "must be >= 0 (seconds)", sim.locks.gap_s)
    every = sim.timeseries.every_s
    require(every >= 0, "sim.timeseries.every_s", "must be >= 0 (seconds; 0 = off)", every)
    if every:
        k = every / sim.dt
        require(abs(k - round(k)) < 1e-9 and round(k) >= 1, "sim.timeseries.every_s",
                f"must be 0 or a positive multiple of sim.dt ({sim.dt})", every)


def nearest_intruder(obs) -> np.ndarray:
    """(n,) each ownship's nearest sensed intruder by range rho (-1 for none; on an exact tie
    the first in `obs` order). `obs` rows sorted by ownship."""
    nearest = np.full(obs.n, -1, dtype=np.int64)
    if obs.own.size == 0:
        return nearest
    rho = obs.states[:, 0]
    has = np.flatnonzero(obs.counts)
    min_rho = np.full(obs.n, np.inf)
    min_rho[has] = np.minimum.reduceat(rho, obs.starts[has])
    hit = np.flatnonzero(rho == min_rho[obs.own])[::-1]   # reversed: the first hit is kept
    nearest[obs.own[hit]] = obs.intruder[hit]
    return nearest


def mutual_nearest(nearest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j), i < j: the pairs of aircraft each of which is the other's nearest sensed
    intruder (`nearest`: (n,) index of each aircraft's nearest, -1 for none)."""
    i = np.flatnonzero(nearest > np.arange(nearest.size))
    j = nearest[i]
    keep = nearest[j] == i
    return i[keep], j[keep]


class LockTracker:
    """Runs of steps of each candidate pair (keyed by `metrics.pair_keys`); a run goes on
    across gaps of up to `gap_steps` steps without the pair, and lasts from its first step
    to its last (gaps inside it included)."""

    def __init__(self, min_steps: float, gap_steps: int = 0):
        self.min_steps = float(min_steps)   # a run longer than this many steps is a lock
        self.gap_steps = int(gap_steps)
        self.keys = np.empty(0, dtype=np.int64)    # sorted, the pairs of the open runs
        self.first = np.empty(0, dtype=np.int64)   # step of each run's first step
        self.last = np.empty(0, dtype=np.int64)    # step of its latest step
        self.excess = np.empty(0)                  # route excess flown in it so far, m
        self.t = -1
        self.done_steps: list[np.ndarray] = []
        self.done_excess: list[np.ndarray] = []

    def update(self, keys: np.ndarray, excess: np.ndarray, t: int | None = None) -> None:
        """Feed step `t`'s candidate pairs (unique keys) and their route excess (m); `t`
        defaults to the step after the last one fed."""
        self.t = self.t + 1 if t is None else int(t)
        if keys.size == 0 and self.keys.size == 0:   # no candidate and no open run
            return
        order = np.argsort(keys)
        keys, excess = keys[order], excess[order].astype(float)
        pos = np.searchsorted(self.keys, keys)
        pos_c = np.minimum(pos, max(self.keys.size - 1, 0))
        if self.keys.size and keys.size:
            cont = self.keys[pos_c] == keys
        else:
            cont = np.zeros(keys.size, bool)
        seen = np.zeros(self.keys.size, bool)
        seen[pos_c[cont]] = True
        self.last[seen] = self.t
        self.excess[pos_c[cont]] += excess[cont]
        ended = ~seen & (self.t - self.last > self.gap_steps)
        self._close(ended)
        keep = ~ended
        new = ~cont
        keys = np.concatenate([self.keys[keep], keys[new]])
        order = np.argsort(keys, kind="stable")
        self.keys = keys[order]
        self.first = np.concatenate([self.first[keep],
                                     np.full(int(new.sum()), self.t)])[order]
        self.last = np.concatenate([self.last[keep], np.full(int(new.sum()), self.t)])[order]
        self.excess = np.concatenate([self.excess[keep], excess[new]])[order]

    def _lengths(self) -> np.ndarray:
        return self.last - self.first + 1

    def _close(self, ended: np.ndarray) -> None:
        locked = ended & (self._lengths() > self.min_steps)
        if locked.any():
            self.done_steps.append(self._lengths()[locked])
            self.done_excess.append(self.excess[locked])

    def locked_now(self) -> int:
        """Open runs already longer than the lock time."""
        return int(np.count_nonzero(self._lengths() > self.min_steps))

    def episodes(self) -> tuple[np.ndarray, np.ndarray]:
        """(steps, excess m) of every lock so far, the open ones included."""
        open_ = self._lengths() > self.min_steps
        return (np.concatenate(self.done_steps + [self._lengths()[open_]]),
                np.concatenate(self.done_excess + [self.excess[open_]]))


class Recorder:
    """Locked pairs (always) and the time series (when `sim.timeseries.every_s` > 0)."""

    def __init__(self, sim):
        self.dt = float(sim.dt)
        self.step_len = float(sim.speed) * self.dt
        self.locks = LockTracker(float(sim.locks.min_s) / self.dt,
                                 int(round(float(sim.locks.gap_s) / self.dt)))
        every = float(sim.timeseries.every_s)
        self.every = int(round(every / self.dt)) if every > 0 else 0
        self.total_excess = 0.0
        self.arrivals = 0
        self.rows: list[tuple] = []

    def step(self, sim, advisory, nearest, dist_before, dist_after, arrival_radius) -> None:
        """Account one step: `nearest` (n,) each aircraft's nearest sensed intruder (-1 for
        none), distances to destination before and after the move, m."""
        excess = self.step_len - (dist_before - dist_after)
        self.total_excess += float(excess.sum())
        cand = (advisory != COC) & (dist_after > dist_before)
        if cand.any():
            i, j = mutual_nearest(nearest)
            ok = cand[i] & cand[j]
            i, j = i[ok], j[ok]
        else:
            i = j = np.empty(0, dtype=np.int64)
        self.locks.update(pair_keys(sim.ids[i], sim.ids[j]), excess[i] + excess[j], sim.t)
        self.arrivals += int(np.count_nonzero(dist_after < arrival_radius))
        if self.every and (sim.t + 1) % self.every == 0:
            n = advisory.size
            self.rows.append(((sim.t + 1) * self.dt, n, int(sim._next), self.arrivals,
                              int(np.count_nonzero(advisory != COC)),
                              int(sim.nmac.pair_steps), self.locks.locked_now(),
                              float(dist_before.mean()) if n else float("nan")))

    def summary(self) -> dict:
        steps, excess = self.locks.episodes()
        return {
            "locked_pairs": int(steps.size),
            "locked_mean_s": float(steps.mean() * self.dt) if steps.size else float("nan"),
            "locked_excess_frac": float(excess.sum() / self.total_excess)
            if self.total_excess > 0 else float("nan"),
        }

    def series(self) -> pd.DataFrame | None:
        """The time series (None when off)."""
        if not self.every:
            return None
        return pd.DataFrame(self.rows, columns=list(SERIES_COLUMNS))
