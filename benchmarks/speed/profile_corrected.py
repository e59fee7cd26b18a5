"""Where the time of a corrected-CAS airspace run goes, stage by stage (issue 35, item 2).

    python benchmarks/speed/profile_corrected.py [--duration 1000] [--rate 40]
        [--cas corrected_closest] [--reference] [hydra overrides ..., e.g. cas.forward=numba]

Runs `Airspace.step` with its stage timer on (`dac.sim.airspace.StageTimer`) and the corrected
CAS marking its own stages within "decide" (`CorrectedCAS.timer`): the reference path's
destination features, encoding (slot selection + scaling), Q_lo over the slots, the torch
forward and the corrected sum + argmax; the compiled path's kernel stages. The network is the
flown one of the config (trained once into the artifact cache if missing: set DAC_OUTPUTS to a
scratch folder and pass e.g. correction.dqn.total_steps=3000 for a benchmark network; the
speed does not depend on how well it is trained). Prints seconds, share, us per
aircraft-step and the load.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace, StageTimer


def warm_up(cfg, cas, steps: int) -> None:
    """Fly `steps` steps of a throwaway run of `cas` (loads the compiled kernels), then reset
    any memory the CAS keeps across steps."""
    sim = Airspace(cfg, cas)
    for _ in range(steps):
        sim.step()
    reset = getattr(cas, "reset", None)
    if reset is not None:
        reset()


class CpuStageTimer(StageTimer):
    """A StageTimer on this thread's CPU clock: on a loaded machine the wall clock charges
    each stage with the time other processes held the cores."""

    def __init__(self):
        super().__init__()
        self._last = time.thread_time()

    def start(self) -> None:
        self._last = time.thread_time()

    def mark(self, stage: str) -> None:
        now = time.thread_time()
        self.seconds[stage] = self.seconds.get(stage, 0.0) + now - self._last
        self._last = now


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1000.0)
    ap.add_argument("--rate", type=float, default=40.0)
    ap.add_argument("--cas", default="corrected_closest")
    ap.add_argument("--warmup", type=int, default=20,
                    help="steps of a throwaway run first (the compiled kernels' load from "
                         "numba's cache, ~0.5-1 s per process, is left out of the profile)")
    ap.add_argument("--reference", action="store_true",
                    help="fly the numpy reference encoding over the table's lookups (the "
                         "default path before the compiled step), on backend=numba")
    ap.add_argument("--clock", default="cpu", choices=("cpu", "wall"),
                    help="stage times on this thread's CPU clock (default) or the wall clock")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cfg = compose([f"cas={args.cas}", f"rate={args.rate}", f"sim.duration_s={args.duration}",
                   "sim.progress=false", *args.overrides])
    cas = make_cas(cfg)
    if args.reference:
        cas.backend = "numpy"
    warm_up(cfg, cas, args.warmup)
    timer = CpuStageTimer() if args.clock == "cpu" else StageTimer()
    cas.timer = timer
    sim = Airspace(cfg, cas)
    sim.timer = timer
    airborne = []
    load0 = os.getloadavg()
    t0, c0 = time.perf_counter(), time.process_time()
    while sim.t < sim.n_steps:
        airborne.append(sim.n)
        sim.step()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    acc = timer.seconds
    total = sum(acc.values())
    steps = sim.aircraft_steps
    fh = steps * float(cfg.sim.dt) / 3600.0
    forward = cfg.cas.get("forward", "torch")
    path = "reference" if args.reference else f"{cfg.backend} forward={forward}"
    print(f"cas={args.cas} path={path} rate={args.rate:g} "
          f"duration={args.duration:g}s wall={wall:.2f}s cpu={cpu:.2f}s "
          f"aircraft-steps={steps} s/fh={wall / fh:.4f} airborne mean={np.mean(airborne):.0f} "
          f"load before={load0[0]:.2f} after={os.getloadavg()[0]:.2f}")
    print(f"stage clock: {args.clock}")
    print("| stage | s | share | us / aircraft-step |\n|---|---|---|---|")
    for stage, s in sorted(acc.items(), key=lambda kv: -kv[1]):
        print(f"| {stage} | {s:.2f} | {100 * s / total:.1f}% | {1e6 * s / steps:.2f} |")
    print(f"| total | {total:.2f} | 100% | {1e6 * total / steps:.2f} |")


if __name__ == "__main__":
    main()
