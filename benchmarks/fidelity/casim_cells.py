"""Airspace cells in our mode and the authors' (CASIM) mode, one process, rows to a CSV.

    python -m benchmarks.fidelity.casim_cells --out outputs/casim/cells.csv --cas nocas \
        vicas_multi \
        --rates 5 20 60 --seeds 0 1 --modes default casim
    python -m benchmarks.fidelity.casim_cells --out outputs/casim/rate60.csv --tag grid25 \
        --cas vicas_multi --rates 60 --seeds 0 -- mdp=mid3_25

`--modes`: `default` (our simulator), `casim` (both `sim.casim` flags on), `shared` or
`unwrapped` (one flag). Trailing arguments after `--` are Hydra overrides for every cell
(`mdp=mid3_25`, `sim.speed=49.6824`, ...), recorded with `--tag`. Each row is the airspace
parquet row plus `nmac_casim_order`: the paper's NMAC rate counted as CASIM's `run_stats`
counts it, after the move and before arrivals are removed (`<=` the NMAC radius), so the
effect of the step order on the metric is measured in the same run. A cell already in the
CSV (same tag, mode, CAS, rate, seed) is skipped, so a rerun resumes.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from dac.cas.base import make_cas
from dac.core.artifacts import atomic_write
from dac.core.config import compose
from dac.sim import metrics
from dac.sim.airspace import Airspace

MODES = {
    "default": ["sim.casim.shared_sensor=false", "sim.casim.unwrapped_heading_error=false"],
    "casim": ["sim.casim.shared_sensor=true", "sim.casim.unwrapped_heading_error=true"],
    "shared": ["sim.casim.shared_sensor=true", "sim.casim.unwrapped_heading_error=false"],
    "unwrapped": ["sim.casim.shared_sensor=false", "sim.casim.unwrapped_heading_error=true"],
}
KEY = ["tag", "mode", "cas", "rate", "seed"]


class PostMoveCount:
    """Wraps the kinematics: counts NMAC pairs (<= radius) on the positions after each move,
    before arrivals are removed, as CASIM's `run_stats` / `check_NMAC` do."""

    def __init__(self, kin, radius: float):
        self.kin, self.radius = kin, radius
        self.dt = kin.dt
        self.pair_steps = 0
        self.aircraft_steps = 0

    def new_headings(self, *args):
        return self.kin.new_headings(*args)

    def move(self, xy, heading, speed):
        out = self.kin.move(xy, heading, speed)
        if out.shape[0] > 1:
            self.pair_steps += len(cKDTree(out).query_pairs(self.radius, output_type="ndarray"))
        self.aircraft_steps += out.shape[0]
        return out


def run_cell(overrides: list[str]) -> dict:
    cfg = compose(["sim=airspace", "sim.progress=false", *overrides])
    cas = make_cas(cfg)
    t0 = time.perf_counter()
    sim = Airspace(cfg, cas)
    count = PostMoveCount(sim.kin, float(cfg.sim.nmac_radius))
    sim.kin = count
    sim.run()
    row = {"cas": cas.name, "rate": float(cfg.rate), "seed": int(cfg.seed)}
    row.update({f"casim_{k}": bool(v) for k, v in cfg.sim.casim.items()})
    row.update(sim.summary())
    row["nmac_casim_order"] = metrics.nmac_paper(count.pair_steps,
                                                 count.aircraft_steps * float(cfg.sim.dt))
    row["wall_s"] = time.perf_counter() - t0
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--tag", default="base")
    ap.add_argument("--cas", nargs="+", required=True)
    ap.add_argument("--rates", nargs="+", type=float, required=True)
    ap.add_argument("--seeds", nargs="+", type=int, required=True)
    ap.add_argument("--modes", nargs="+", default=["default", "casim"], choices=list(MODES))
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    done = pd.read_csv(args.out) if args.out.exists() else pd.DataFrame(columns=KEY)
    have = {tuple(r) for r in done[KEY].astype(str).itertuples(index=False)}
    for rate in args.rates:
        for cas in args.cas:
            for seed in args.seeds:
                for mode in args.modes:
                    key = (args.tag, mode, cas, str(float(rate)), str(seed))
                    if key in have:
                        continue
                    row = run_cell([f"cas={cas}", f"rate={rate:g}", f"seed={seed}",
                                    *MODES[mode], *args.overrides])
                    row = {"tag": args.tag, "mode": mode, **row,
                           "overrides": " ".join(args.overrides)}
                    done = pd.concat([done, pd.DataFrame([row])], ignore_index=True)
                    args.out.parent.mkdir(parents=True, exist_ok=True)
                    with atomic_write(args.out) as tmp:
                        done.to_csv(tmp, index=False)
                    print(f"{args.tag} {mode} {cas} rate={rate:g} seed={seed}: "
                          f"nmac={row['nmac_paper']:.3f} (casim order "
                          f"{row['nmac_casim_order']:.3f}) route={row['route_len_norm']:.3f} "
                          f"alert={row['alert_frac']:.4f} "
                          f"dropped={row['alerts_dropped_frac']:.3f} "
                          f"airborne={row['mean_airborne']:.0f} wall={row['wall_s']:.0f}s",
                          flush=True)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
