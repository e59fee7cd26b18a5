"""Trajectory samples (SPEC section 6): a scripted encounter flown with one CAS.

Every aircraft flies the CAS (one episode of the batch engine, not stopped at an NMAC);
returns one row per aircraft and step: position, heading, advisory.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from dac.core.config import require
from dac.sim.episodes import EpisodeBatch
from dac.sim.traffic import Kinematics
from dac.table.mdp import ACTION_NAMES


def validate(cfg) -> None:
    sim = cfg.sim
    require(len(sim.aircraft) >= 1, "sim.aircraft", "needs at least one aircraft",
            len(sim.aircraft))


def fly(cfg, cas, aircraft=None) -> pd.DataFrame:
    """Trajectories of the scripted encounter `aircraft` (default `cfg.sim.aircraft`)."""
    sim = cfg.sim
    aircraft = list(aircraft if aircraft is not None else sim.aircraft)
    xy = np.array([[[a["x"], a["y"]] for a in aircraft]], dtype=float)
    heading = np.deg2rad(np.array([[a["heading_deg"] for a in aircraft]], dtype=float))
    dest = np.array([[[a["dest_x"], a["dest_y"]] for a in aircraft]], dtype=float)
    batch = EpisodeBatch(Kinematics.from_config(cfg), xy, heading, dest, sim.speed,
                         sim.sensing_range, sim.nmac_radius, sim.arrival_radius, sim.max_steps,
                         stop_at_nmac=False)
    n = len(aircraft)
    rows = [dict(t=0, aircraft=np.arange(n), x=batch.xy[:, 0].copy(), y=batch.xy[:, 1].copy(),
                 heading_deg=np.rad2deg(batch.heading), advisory=np.full(n, -1),
                 arrived=np.zeros(n, bool))]

    def record(b):
        rows.append(dict(t=b.t, aircraft=np.arange(n), x=b.xy[:, 0].copy(),
                         y=b.xy[:, 1].copy(), heading_deg=np.rad2deg(b.heading),
                         advisory=b.last_advisory.copy(), arrived=b.arrived.copy()))

    res = batch.run(cas, record)
    df = pd.concat([pd.DataFrame(r) for r in rows], ignore_index=True)
    df["t"] = df["t"] * float(sim.dt)
    df["action"] = [ACTION_NAMES[a] if a >= 0 else "" for a in df["advisory"]]
    df.insert(0, "cas", cas.name)
    df["min_sep"] = float(res.min_sep[0])
    df["nmac"] = bool(res.min_sep[0] < sim.nmac_radius)
    return df


def run(cfg, cas) -> pd.DataFrame:
    return fly(cfg, cas)
