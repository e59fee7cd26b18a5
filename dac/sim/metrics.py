"""Metrics of the airspace and stress-test experiments (SPEC sections 4 and 5).

Every metric is a small pure function of counts or traces, so that each can be checked on a
hand-built case. The simulators accumulate the counts; these functions turn them into the
numbers that go into the parquet rows.
"""

from __future__ import annotations

import numpy as np

# encounter-distribution bins: 1, 2, 3, 4, 5 and ">= 6" intruders
ENCOUNTER_BINS = ("enc_1", "enc_2", "enc_3", "enc_4", "enc_5", "enc_6plus")


def nmac_paper(nmac_pair_steps: float, aircraft_seconds: float) -> float:
    """NMAC rate as the paper computed it: pairs closer than the NMAC radius summed over
    steps, per aircraft-second flown, times 1e3 (the paper's "NMAC / flight hour x 1e-3")."""
    if aircraft_seconds <= 0:
        return float("nan")
    return 1e3 * float(nmac_pair_steps) / float(aircraft_seconds)


def nmac_events_per_fh(nmac_events: float, aircraft_seconds: float) -> float:
    """Aviation NMAC rate: distinct NMAC events (a pair entering the radius) per flight hour."""
    if aircraft_seconds <= 0:
        return float("nan")
    return float(nmac_events) / (float(aircraft_seconds) / 3600.0)


def pair_keys(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Order-free int64 keys of aircraft-id pairs (ids below 2**31)."""
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return (lo << 31) | hi


class NmacEventCounter:
    """Counts distinct NMAC events from the pairs inside the NMAC radius at each step.

    An event is a pair inside the radius at a step that was not inside it at the previous
    step; a pair staying inside for several steps is one event.
    """

    def __init__(self):
        self.previous = np.empty(0, dtype=np.int64)
        self.events = 0
        self.pair_steps = 0

    def update(self, keys: np.ndarray) -> int:
        """Feed the pair keys inside the radius at this step; returns the new events."""
        keys = np.asarray(keys, dtype=np.int64)
        if keys.size == 0 and self.previous.size == 0:   # most steps: nothing, before or now
            return 0
        keys = np.unique(keys)
        new = int(np.count_nonzero(~np.isin(keys, self.previous, assume_unique=True)))
        self.events += new
        self.pair_steps += keys.size
        self.previous = keys
        return new


def count_nmac(steps_pairs) -> tuple[int, int]:
    """(pair_steps, events) of a trace: an iterable of per-step collections of (i, j) pairs
    inside the NMAC radius."""
    counter = NmacEventCounter()
    for pairs in steps_pairs:
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        counter.update(pair_keys(pairs[:, 0], pairs[:, 1]))
    return counter.pair_steps, counter.events


def route_length_norm(flown: np.ndarray, straight: np.ndarray, arrival_radius: float) -> float:
    """Normalized route length over arrived aircraft: sum of (flown length + arrival radius)
    over the sum of straight-line start-to-destination lengths."""
    flown = np.asarray(flown, dtype=float)
    straight = np.asarray(straight, dtype=float)
    if flown.size == 0 or straight.sum() <= 0:
        return float("nan")
    return float((flown + arrival_radius).sum() / straight.sum())


def encounter_counts(n_intruders: np.ndarray) -> np.ndarray:
    """Counts (6,) of aircraft-steps with 1, 2, 3, 4, 5 and >= 6 intruders sensed
    (aircraft-steps with none are not encounters)."""
    n = np.asarray(n_intruders, dtype=np.int64)
    n = n[n > 0]
    return np.bincount(np.minimum(n, len(ENCOUNTER_BINS)) - 1, minlength=len(ENCOUNTER_BINS))


def encounter_distribution(counts: np.ndarray) -> np.ndarray:
    """Normalise encounter-bin counts to a distribution (all NaN if there were none)."""
    counts = np.asarray(counts, dtype=float)
    total = counts.sum()
    return counts / total if total > 0 else np.full(counts.shape, np.nan)


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    """Total-variation distance D_TV = half the L1 distance between two distributions."""
    return 0.5 * float(np.abs(np.asarray(p, float) - np.asarray(q, float)).sum())


def severity(d_min: np.ndarray, nmac_radius: float) -> np.ndarray:
    """NMAC severity max(0, 1 - d_min / NMAC radius)."""
    return np.maximum(0.0, 1.0 - np.asarray(d_min, dtype=float) / nmac_radius)


def binomial_se(p: float, n: int) -> float:
    """Standard error of a proportion p estimated from n trials."""
    return float(np.sqrt(p * (1.0 - p) / n)) if n > 0 else float("nan")


def mean_se(x) -> tuple[float, float]:
    """Mean and standard error of the mean (ddof 1; NaN s.e. for fewer than 2 values)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    se = float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else float("nan")
    return float(x.mean()), se
