"""Where the time of a table-CAS airspace run goes, stage by stage (issue 10's profile).

    python benchmarks/speed/profile_multi.py [--duration 1000] [--rate 60] [--fusion min]
        [--backend numpy|numba] [--observe numpy|numba] [--table path.npy]
        [hydra overrides ...]

Runs `Airspace.step` with its stage timer on (`dac.sim.airspace.StageTimer`): take-offs,
pair search (k-d tree), relative states (`observe`), metrics, the CAS's own stages
(interpolation weights, Q gather + weighted sum, fusion, argmax; `TimedTableCAS`), the rest
of "decide" and steering (turn + move + arrivals). The numpy backend times the reference
path's stages separately; the numba backend's fused kernel does weights, gather, fusion and
argmax in one call (reported as one stage). `--observe` picks the relative states' path
apart from the lookups' (default: the backend's, as `Airspace` does; both give the same
arrays bit for bit). Prints seconds, share, us per aircraft-step and pairs per step.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from dac.cas.base import TableCAS, closest_rows, greedy, segment_reduce
from dac.core.config import compose
from dac.sim.airspace import Airspace, StageTimer
from dac.table.grid import Grid
from dac.table.mdp import PairwiseModel
from dac.table.vi import QTable, table_from_config


class TimedTableCAS:
    """A table CAS whose `advise` marks its own stages on the airspace's StageTimer (within
    `Airspace.step`'s "decide"): the numpy path stage by stage, the numba path's fused
    kernel as one stage. Same advisories as `cas.advise`."""

    def __init__(self, cas: TableCAS, timer: StageTimer, backend: str):
        self.cas, self.timer, self.backend, self.name = cas, timer, backend, cas.name
        self.pairs: list[int] = []

    def advise(self, obs) -> np.ndarray:
        cas, mark = self.cas, self.timer.mark
        self.pairs.append(obs.own.shape[0])
        mark("decide")  # (nothing: the boundary of the CAS's own stages)
        if self.backend == "numba":
            advisory = cas.advise(obs)
            mark("fused kernel (weights+gather+fusion+argmax)")
            return advisory
        table = cas.table
        if cas.fusion == "closest":
            has, rows = closest_rows(obs)
            states = obs.states[rows]
        else:
            states = obs.states
        mark("fusion")
        if states.shape[0]:
            sub = table._speed_slice(states)
            grid, q = sub if sub is not None else (table.grid, table.q)
            idx, w = grid.interpolants(states if sub is None else states[:, :3], prune=True)
            mark("interpolation weights")
            g = q[idx]
            mark("Q gather")
            out = np.einsum("mk,mka->ma", w, g)
            out[states[:, 0] > table.grid.rho_max] = table.q_terminal
            mark("weighted sum")
        else:
            out = np.empty((0, 6))
        if cas.fusion != "closest":
            ufunc = np.minimum if cas.fusion == "min" else np.add
            has, out = segment_reduce(obs, out, ufunc)
        mark("fusion")
        advisory = greedy(has, out)
        mark("argmax")
        return advisory


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1000.0)
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--fusion", default="min", choices=TableCAS.FUSIONS)
    ap.add_argument("--backend", default="numpy", choices=("numpy", "numba"))
    ap.add_argument("--observe", choices=("numpy", "numba"),
                    help="backend of the relative states (default: --backend)")
    ap.add_argument("--table", help="a saved Q array (.npy) of the mdp, instead of the cache")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    observe_backend = args.observe or args.backend
    cfg = compose([f"rate={args.rate}", f"sim.duration_s={args.duration}",
                   f"backend={args.backend}", *args.overrides])
    if args.table:
        grid = Grid.from_config(cfg.mdp.grid)
        model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
        table = QTable(grid, model, np.load(args.table), backend=args.backend)
    else:
        table = table_from_config(cfg, progress=False)
    timer = StageTimer()
    cas = TimedTableCAS(TableCAS("profile", table, args.fusion), timer, args.backend)
    sim = Airspace(cfg, cas)
    sim.backend = observe_backend   # the relative states' path (same arrays either way)
    sim.timer = timer
    airborne = []
    t0, c0 = time.perf_counter(), time.process_time()
    while sim.t < sim.n_steps:
        airborne.append(sim.n)
        sim.step()
    wall = time.perf_counter() - t0
    acc, pairs = timer.seconds, cas.pairs or [0]
    cpu = time.process_time() - c0
    total = sum(acc.values())
    steps = sim.aircraft_steps
    print(f"fusion={args.fusion} backend={args.backend} observe={observe_backend} "
          f"rate={args.rate:g} "
          f"duration={args.duration:g}s wall={wall:.2f}s cpu={cpu:.2f}s aircraft-steps={steps} "
          f"pairs/step mean={np.mean(pairs):.0f} max={np.max(pairs)} "
          f"airborne mean={np.mean(airborne):.0f} end={sim.n} load={os.getloadavg()}")
    print("| stage | s | share | us / aircraft-step |\n|---|---|---|---|")
    for stage, s in sorted(acc.items(), key=lambda kv: -kv[1]):
        print(f"| {stage} | {s:.2f} | {100 * s / total:.1f}% | {1e6 * s / steps:.2f} |")
    print(f"| total | {total:.2f} | 100% | {1e6 * total / steps:.2f} |")


if __name__ == "__main__":
    main()
