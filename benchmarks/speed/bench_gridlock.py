"""A gridlocked airspace cell, timed back to back in one process: No CAS, VICASMulti on the
one-kernel step (`dac.table.kernels_airspace`, the default) on --threads numba threads and on one
(`sim.threads=1`), and VICASMulti on the previous compiled path (k-d tree + `observe` +
`fused_advice`), same traffic.

    python benchmarks/speed/bench_gridlock.py [--rate 60] [--seed 1] [--duration 5000]
        [--threads N] [hydra overrides ...]

Prints per run: wall s, CPU s, aircraft-steps, mean airborne, ratio to No CAS, whether the
metrics agree with the previous path, peak RSS and the load average (the machine is shared);
then, on VICASMulti's last state, the sensed pairs, the rows the min fusion interpolated
with and without its skip, and the kernel's time a step each way.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numba
import numpy as np
from _timing import timed  # benchmarks/speed/_timing.py: the script's folder is on sys.path

from dac.cas.base import TableCAS, make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace
from dac.table.vi import table_from_config


class PreviousPath(TableCAS):
    """VICASMulti without the one-kernel step: sense, observe, then `advise`."""

    airspace_step = None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=5000.0)
    ap.add_argument("--threads", type=int, default=numba.config.NUMBA_NUM_THREADS)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    numba.set_num_threads(args.threads)
    cfg = compose([f"rate={args.rate:g}", f"seed={args.seed}",
                   f"sim.duration_s={args.duration:g}", *args.overrides])
    table = table_from_config(cfg, progress=False)
    multi = make_cas(compose([f"rate={args.rate:g}", "cas=vicas_multi", *args.overrides]))
    small = compose(["sim.duration_s=50", f"rate={args.rate:g}", *args.overrides])
    Airspace(small, multi).run()    # compile / load the kernels outside the timings
    one = compose([f"rate={args.rate:g}", f"seed={args.seed}", f"sim.duration_s={args.duration:g}",
                   "sim.threads=1", *args.overrides])
    runs = {"nocas": (cfg, make_cas(compose(["cas=nocas"]))), "vicas_multi": (cfg, multi),
            "vicas_multi (1 thread)": (one, multi),
            "vicas_multi (previous path)": (cfg, PreviousPath("vicas_multi", table, "min"))}
    out = {}
    for name, (c, cas) in runs.items():
        out[name] = timed(c, cas)
    base = out["nocas"][1]
    prev = out["vicas_multi (previous path)"][0].summary()
    print(f"rate={args.rate:g} seed={args.seed} duration={args.duration:g}s "
          f"numba threads={args.threads} load={os.getloadavg()}")
    print("| run | wall s | CPU s | aircraft-steps | mean airborne | wall / No CAS | "
          "metrics = previous path |\n|---|---|---|---|---|---|---|")
    for name, (sim, wall, cpu) in out.items():
        same = "" if name == "nocas" else str(sim.summary() == prev)
        print(f"| {name} | {wall:.1f} | {cpu:.1f} | {sim.aircraft_steps} | "
              f"{sim.summary()['mean_airborne']:.0f} | {wall / base:.1f} | {same} |")
    # the min fusion's skip on the last state: rows interpolated against sensed pairs
    sim = out["vicas_multi"][0]
    speed = np.full(sim.n, sim.speed)
    r_cfg = (sim.sensing_range, sim.nmac_radius, "min")
    for skip in (False, True):
        counts, *_, rows = table.airspace_advice(sim.xy, sim.heading, speed, *r_cfg, skip=skip,
                                                 with_rows=True)
        t0 = time.perf_counter()
        for _ in range(10):
            table.airspace_advice(sim.xy, sim.heading, speed, *r_cfg, skip=skip)
        print(f"last state, {sim.n} aircraft, skip={skip}: {counts.sum()} sensed pairs, "
              f"{rows.sum()} rows interpolated, {(time.perf_counter() - t0) / 10 * 1e3:.2f} "
              f"ms a step")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss:.0f} MiB; load after {os.getloadavg()}")


if __name__ == "__main__":
    main()
