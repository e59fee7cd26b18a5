"""What an airspace run records beside its tallies: locked pairs and a per-run time series.

`Recorder.step(sim, obs, advisory, dist_after)` is called once per `Airspace.step`, after
every aircraft has moved and before the arrived ones are removed.

Locked pair (conf/sim/airspace.yaml `locks`): two aircraft that are each other's nearest
sensed intruder, both flying an advisory (non-COC), both farther from their destinations
after the step than before it, at every step of a run of consecutive steps lasting longer
than `sim.locks.min_s` seconds. Per run (`summary()`): `locked_pairs` (such episodes; one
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

from dac.config import require
from dac.mdp import COC
from dac.metrics import pair_keys

SERIES_COLUMNS = ("time_s", "airborne", "takeoffs", "arrivals", "alerting",
                  "nmac_pair_steps", "locked_pairs", "mean_dest_dist_m")
LOCK_COLUMNS = ("locked_pairs", "locked_mean_s", "locked_excess_frac")


def validate(sim) -> None:
    require(sim.locks.min_s >= 0, "sim.locks.min_s", "must be >= 0 (seconds)", sim.locks.min_s)
    every = sim.timeseries.every_s
    require(every >= 0, "sim.timeseries.every_s", "must be >= 0 (seconds; 0 = off)", every)
    if every:
        k = every / sim.dt
        require(abs(k - round(k)) < 1e-9 and round(k) >= 1, "sim.timeseries.every_s",
                f"must be 0 or a positive multiple of sim.dt ({sim.dt})", every)


def mutual_nearest(obs) -> tuple[np.ndarray, np.ndarray]:
    """(i, j), i < j: the pairs of aircraft each of which is the other's nearest sensed
    intruder (by range rho; `obs` rows sorted by ownship)."""
    n = obs.n
    if obs.own.size == 0:
        e = np.empty(0, dtype=np.int64)
        return e, e
    rho = obs.states[:, 0]
    has = np.flatnonzero(obs.counts)
    min_rho = np.full(n, np.inf)
    min_rho[has] = np.minimum.reduceat(rho, obs.starts[has])
    hit = rho == min_rho[obs.own]
    nearest = np.full(n, -1, dtype=np.int64)
    nearest[obs.own[hit]] = obs.intruder[hit]
    i = np.flatnonzero(nearest > np.arange(n))
    j = nearest[i]
    keep = nearest[j] == i
    return i[keep], j[keep]


class LockTracker:
    """Runs of consecutive steps of each candidate pair (keyed by `metrics.pair_keys`)."""

    def __init__(self, min_steps: float):
        self.min_steps = float(min_steps)   # a run longer than this many steps is a lock
        self.keys = np.empty(0, dtype=np.int64)    # sorted, the pairs of the last step
        self.steps = np.empty(0, dtype=np.int64)   # steps each has lasted
        self.excess = np.empty(0)                  # route excess flown so far in it, m
        self.done_steps: list[np.ndarray] = []
        self.done_excess: list[np.ndarray] = []

    def update(self, keys: np.ndarray, excess: np.ndarray) -> None:
        """Feed this step's candidate pairs (unique keys) and their route excess (m)."""
        order = np.argsort(keys)
        keys, excess = keys[order], excess[order]
        pos = np.searchsorted(self.keys, keys)
        pos_c = np.minimum(pos, max(self.keys.size - 1, 0))
        if self.keys.size and keys.size:
            cont = self.keys[pos_c] == keys
        else:
            cont = np.zeros(keys.size, bool)
        steps = np.ones(keys.size, dtype=np.int64)
        acc = excess.astype(float)
        steps[cont] += self.steps[pos_c[cont]]
        acc[cont] += self.excess[pos_c[cont]]
        ended = np.ones(self.keys.size, bool)
        ended[pos_c[cont]] = False
        self._close(ended)
        self.keys, self.steps, self.excess = keys, steps, acc

    def _close(self, ended: np.ndarray) -> None:
        locked = ended & (self.steps > self.min_steps)
        if locked.any():
            self.done_steps.append(self.steps[locked])
            self.done_excess.append(self.excess[locked])

    def locked_now(self) -> int:
        """Pairs whose current run is already longer than the lock time."""
        return int(np.count_nonzero(self.steps > self.min_steps))

    def episodes(self) -> tuple[np.ndarray, np.ndarray]:
        """(steps, excess m) of every lock so far, the running ones included."""
        s = self.done_steps + [self.steps[self.steps > self.min_steps]]
        e = self.done_excess + [self.excess[self.steps > self.min_steps]]
        return np.concatenate(s), np.concatenate(e)


class Recorder:
    """Locked pairs (always) and the time series (when `sim.timeseries.every_s` > 0)."""

    def __init__(self, sim):
        self.dt = float(sim.dt)
        self.step_len = float(sim.speed) * self.dt
        self.locks = LockTracker(float(sim.locks.min_s) / self.dt)
        every = float(sim.timeseries.every_s)
        self.every = int(round(every / self.dt)) if every > 0 else 0
        self.total_excess = 0.0
        self.arrivals = 0
        self.rows: list[tuple] = []

    def step(self, sim, obs, advisory, dist_after, arrival_radius) -> None:
        dist_before = obs.dest_dist
        excess = self.step_len - (dist_before - dist_after)
        self.total_excess += float(excess.sum())
        cand = (advisory != COC) & (dist_after > dist_before)
        if cand.any():
            i, j = mutual_nearest(obs)
            ok = cand[i] & cand[j]
            i, j = i[ok], j[ok]
        else:
            i = j = np.empty(0, dtype=np.int64)
        self.locks.update(pair_keys(obs.ids[i], obs.ids[j]), excess[i] + excess[j])
        self.arrivals += int(np.count_nonzero(dist_after < arrival_radius))
        if self.every and (sim.t + 1) % self.every == 0:
            n = obs.n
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
