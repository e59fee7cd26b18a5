"""Alert frequency vs number of intruders (SPEC section 6).

For each k, `samples` random encounters: an ownship at the origin with a uniform heading and
its destination `dest_distance` ahead, and k intruders uniform (by area) in the annulus
rho_min..sensing_range around it, with uniform headings, all at cruise speed. Only the
ownship's advisory is asked for (the pairs are directed ownship -> intruder); the alert
frequency is the fraction of encounters in which it is not COC. The encounters depend only on
(seed, k), the same for every CAS.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from dac.core.config import require
from dac.sim import metrics
from dac.sim.traffic import observe
from dac.table.mdp import COC

ALERTS_STREAM = 3


def validate(cfg) -> None:
    sim = cfg.sim
    ks = [int(k) for k in sim.n_intruders]
    require(len(ks) > 0 and min(ks) >= 1, "sim.n_intruders", "every k must be >= 1", ks)
    require(sim.rho_min < sim.sensing_range, "sim.rho_min",
            f"must be < sim.sensing_range ({sim.sensing_range})", sim.rho_min)


def encounters(sim, k: int, samples: int, rng: np.random.Generator):
    """Aircraft arrays of `samples` encounters of 1 + k aircraft, and the directed pairs."""
    s = samples
    own_heading = rng.uniform(0, 2 * np.pi, size=s)
    r = np.sqrt(rng.uniform(sim.rho_min**2, sim.sensing_range**2, size=(s, k)))
    bearing = rng.uniform(0, 2 * np.pi, size=(s, k))
    int_heading = rng.uniform(0, 2 * np.pi, size=(s, k))
    xy = np.zeros((s, 1 + k, 2))
    xy[:, 1:, 0], xy[:, 1:, 1] = r * np.cos(bearing), r * np.sin(bearing)
    heading = np.concatenate([own_heading[:, None], int_heading], axis=1)
    dest = xy + 0.0
    dest[:, 0, 0] = sim.dest_distance * np.cos(own_heading)
    dest[:, 0, 1] = sim.dest_distance * np.sin(own_heading)
    base = np.arange(s)[:, None] * (1 + k)
    pairs = np.stack([np.broadcast_to(base, (s, k)), base + 1 + np.arange(k)], axis=-1)
    return xy.reshape(-1, 2), heading.ravel(), dest.reshape(-1, 2), pairs.reshape(-1, 2)


def run(cfg, cas) -> pd.DataFrame:
    sim = cfg.sim
    rows = []
    for k in (int(v) for v in sim.n_intruders):
        t0 = time.perf_counter()
        rng = np.random.default_rng([ALERTS_STREAM, int(cfg.seed), k])
        xy, heading, dest, pairs = encounters(sim, k, int(sim.samples), rng)
        obs = observe(xy, heading, np.full(heading.shape, float(sim.speed)), dest, pairs,
                      both_directions=False)
        advisory = cas.advise(obs)[:: 1 + k]
        freq = float(np.mean(advisory != COC))
        rows.append({"cas": cas.name, "n_intruders": k, "seed": int(cfg.seed),
                     "samples": int(sim.samples), "alert_freq": freq,
                     "alert_freq_se": metrics.binomial_se(freq, int(sim.samples)),
                     "wall_s": time.perf_counter() - t0})
    return pd.DataFrame(rows)
