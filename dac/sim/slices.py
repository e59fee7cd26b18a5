"""Policy slices (SPEC section 6): the ownship's advisory over the free intruder's position.

The encounter has four aircraft: the ownship and two intruders fixed by the config, and a
free intruder placed at every point of a square grid (fixed heading). Every grid point is one
encounter; all are decided in one CAS call with directed ownship -> intruder pairs (intruders
beyond the sensing range are not sensed).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from dac.sim.traffic import observe
from dac.table.mdp import ACTION_NAMES


def validate(cfg) -> None:
    """No cross-key check: the ranges of sim.cells and sim.extent are the rule table's."""


def policy_slice(cas, sim) -> pd.DataFrame:
    """Rows (x, y, advisory, action) of the ownship's advisory per free-intruder position."""
    g = np.linspace(-sim.extent, sim.extent, int(sim.cells))
    gx, gy = np.meshgrid(g, g, indexing="xy")
    cells = gx.size
    fixed = [sim.ownship] + list(sim.intruders)
    k = len(fixed) + 1                      # aircraft per encounter
    xy = np.zeros((cells, k, 2))
    heading = np.zeros((cells, k))
    for j, a in enumerate(fixed):
        xy[:, j] = (a.x, a.y)
        heading[:, j] = np.deg2rad(a.heading_deg)
    xy[:, -1, 0], xy[:, -1, 1] = gx.ravel(), gy.ravel()
    heading[:, -1] = np.deg2rad(sim.free_intruder_heading_deg)
    dest = xy.copy()
    h0 = np.deg2rad(sim.ownship.heading_deg)
    dest[:, 0] = (sim.ownship.x + sim.dest_distance * np.cos(h0),
                  sim.ownship.y + sim.dest_distance * np.sin(h0))
    base = np.arange(cells)[:, None] * k
    pairs = np.stack([np.broadcast_to(base, (cells, k - 1)), base + 1 + np.arange(k - 1)],
                     axis=-1).reshape(-1, 2)
    obs = observe(xy.reshape(-1, 2), heading.ravel(), np.full(cells * k, float(sim.speed)),
                  dest.reshape(-1, 2), pairs, sensing_range=float(sim.sensing_range),
                  both_directions=False)
    adv = cas.advise(obs)[::k]
    return pd.DataFrame({"cas": cas.name, "x": gx.ravel(), "y": gy.ravel(), "advisory": adv,
                         "action": np.asarray(ACTION_NAMES)[adv]})


def run(cfg, cas) -> pd.DataFrame:
    return policy_slice(cas, cfg.sim)
