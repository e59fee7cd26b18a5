"""The stress test (SPEC section 5): N aircraft on an annulus, each heading for the far side.

Each aircraft starts at a radius drawn uniformly from [radius_min, radius_max] at one of
`n_angles` evenly spaced angles, heading for the centre; its destination is on the opposite
side (angle + pi) at a radius drawn from the same range. Episodes with two starts closer than
`min_separation` are redrawn. The geometry depends only on (seed, N): every CAS faces the same
episodes.

Metrics per N (one row each):
- p_nmac: fraction of episodes with an NMAC, and its binomial standard error;
- severity_mean: mean over NMAC episodes of max(0, 1 - d/NMAC radius), d the separation at
  the NMAC step (the episode ends there);
- v_closing_ratio: v_closing / v_cruise = cos(heading error to the destination), averaged
  over every aircraft-step of every episode;
- resolution_time_s: mean duration of the episodes in which every aircraft arrived.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
from omegaconf import ListConfig

from dac.core.config import require
from dac.sim import metrics
from dac.sim.episodes import EpisodeBatch
from dac.sim.surveillance import Surveillance, SurveillanceModel
from dac.sim.traffic import Kinematics
from dac.table.vi import check_backend

STRESS_STREAM = 2


def n_list(sim) -> list[int]:
    n = sim.n_aircraft
    return [int(v) for v in n] if isinstance(n, list | tuple | ListConfig) else [int(n)]


def validate(cfg) -> None:
    sim = cfg.sim
    ns = n_list(sim)
    require(len(ns) > 0 and all(n >= 2 for n in ns), "sim.n_aircraft",
            "every number of aircraft must be >= 2", ns)
    require(sim.radius_min <= sim.radius_max, "sim.radius_min",
            f"must be <= sim.radius_max ({sim.radius_max})", sim.radius_min)
    require(sim.n_angles >= max(ns), "sim.n_angles", f"must be >= the largest N ({max(ns)})",
            sim.n_angles)
    SurveillanceModel.from_config(sim)


def draw_episodes(sim, n: int, episodes: int, rng: np.random.Generator):
    """Start positions (E, n, 2), headings (E, n) and destinations (E, n, 2)."""
    two_pi = 2.0 * np.pi

    def draw(e):
        ang = rng.integers(sim.n_angles, size=(e, n)) * (two_pi / sim.n_angles)
        r0 = rng.uniform(sim.radius_min, sim.radius_max, size=(e, n))
        r1 = rng.uniform(sim.radius_min, sim.radius_max, size=(e, n))
        return ang, r0, r1

    ang, r0, r1 = draw(episodes)
    a, b = np.triu_indices(n, k=1)
    while True:
        xy = np.stack([r0 * np.cos(ang), r0 * np.sin(ang)], axis=-1)
        sep = np.linalg.norm(xy[:, a] - xy[:, b], axis=-1).min(axis=1)
        bad = np.flatnonzero(sep < sim.min_separation)
        if bad.size == 0:
            break
        ang[bad], r0[bad], r1[bad] = draw(bad.size)
    far = ang + np.pi
    dest = np.stack([r1 * np.cos(far), r1 * np.sin(far)], axis=-1)
    heading = np.mod(far, two_pi)
    return xy, heading, dest


def run_n(cfg, cas, n: int) -> dict:
    sim = cfg.sim
    t0 = time.perf_counter()
    kin = Kinematics.from_config(cfg)
    model = SurveillanceModel.from_config(sim)
    rng = np.random.default_rng([STRESS_STREAM, int(cfg.seed), n])
    xy, heading, dest = draw_episodes(sim, n, int(sim.episodes), rng)
    results = []
    for start in range(0, int(sim.episodes), int(sim.batch_episodes)):
        sl = slice(start, start + int(sim.batch_episodes))
        surveillance = None if model.ideal else Surveillance(
            model, sim.sensing_range, sim.speed, sim.dt, (int(cfg.seed), n, start))
        batch = EpisodeBatch(kin, xy[sl], heading[sl], dest[sl], sim.speed, sim.sensing_range,
                             sim.nmac_radius, sim.arrival_radius, sim.max_steps,
                             backend=check_backend(str(cfg.get("backend", "numba"))),
                             surveillance=surveillance)
        results.append(batch.run(cas))

    def cat(field):
        return np.concatenate([getattr(r, field) for r in results])

    nmac, nmac_dist = cat("nmac"), cat("nmac_dist")
    arrived, steps = cat("all_arrived"), cat("steps")
    e = nmac.size
    p = float(nmac.mean())
    return {
        "cas": cas.name, "n_aircraft": n, "seed": int(cfg.seed), "episodes": e,
        "p_nmac": p, "p_nmac_se": metrics.binomial_se(p, e),
        "severity_mean": float(metrics.severity(nmac_dist[nmac], sim.nmac_radius).mean())
        if nmac.any() else float("nan"),
        "v_closing_ratio": float(cat("closing_sum").sum() / cat("aircraft_steps").sum()),
        "resolution_time_s": float(steps[arrived].mean() * kin.dt) if arrived.any()
        else float("nan"),
        "all_arrived_frac": float(arrived.mean()),
        "alert_frac": float(cat("alert_steps").sum() / cat("aircraft_steps").sum()),
        "wall_s": time.perf_counter() - t0,
    }


def run(cfg, cas) -> pd.DataFrame:
    return pd.DataFrame([run_n(cfg, cas, n) for n in n_list(cfg.sim)])
