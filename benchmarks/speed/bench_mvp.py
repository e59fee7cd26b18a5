"""MVP in a dense airspace, timed back to back in one process: No CAS, MVP on the compiled
whole step (`dac.cas.kernels_mvp`, backend=numba, the default) on every numba thread and on one
(`sim.threads=1`) and, with --reference, MVP on the numpy path (k-d tree + `observe` +
`MVP.command`, backend=numpy), same traffic.

    python benchmarks/speed/bench_mvp.py [--rate 60] [--seed 1] [--duration 5000] [--reference]
        [hydra overrides ...]

Prints per run: wall s, CPU s, aircraft-steps, mean airborne, alert fraction, ratios to No
CAS (wall and CPU), whether the metrics equal the one-thread run's, peak RSS and the load
average (the machine may be shared).
"""

from __future__ import annotations

import argparse
import os
import resource

import numba
from _timing import timed  # benchmarks/speed/_timing.py: the script's folder is on sys.path

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=5000.0)
    ap.add_argument("--reference", action="store_true", help="also time the numpy path")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    common = [f"rate={args.rate:g}", f"seed={args.seed}", f"sim.duration_s={args.duration:g}",
              *args.overrides]
    cfg = compose(common)
    mvp = compose([*common, "cas=mvp"])
    # compile / load the kernels outside the timings
    small = compose([*common, "cas=mvp", "sim.duration_s=20"])
    Airspace(small, make_cas(small)).run()
    runs = {"nocas": (cfg, make_cas(compose(["cas=nocas"]))),
            f"mvp (compiled, {numba.get_num_threads()} threads)": (mvp, None),
            "mvp (compiled, 1 thread)": (compose([*common, "cas=mvp", "sim.threads=1"]), None)}
    if args.reference:
        runs["mvp (numpy path)"] = (compose([*common, "cas=mvp", "backend=numpy"]), None)
    print(f"rate={args.rate:g} seed={args.seed} duration={args.duration:g}s "
          f"load before={os.getloadavg()}")
    out = {}
    for name, (c, cas) in runs.items():
        out[name] = timed(c, cas if cas is not None else make_cas(c))
    base_w, base_c = out["nocas"][1], out["nocas"][2]
    print("| run | wall s | CPU s | aircraft-steps | mean airborne | alert frac | wall / No CAS "
          "| CPU / No CAS | metrics = 1 thread |\n|---|---|---|---|---|---|---|---|---|")
    one = out["mvp (compiled, 1 thread)"][0].summary()
    for name, (sim, wall, cpu) in out.items():
        s = sim.summary()
        same = "" if name == "nocas" else str(s == one)
        print(f"| {name} | {wall:.1f} | {cpu:.1f} | {sim.aircraft_steps} | "
              f"{s['mean_airborne']:.0f} | {s['alert_frac']:.3f} | {wall / base_w:.1f} | "
              f"{cpu / base_c:.1f} | {same} |")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss:.0f} MiB; load after {os.getloadavg()}")


if __name__ == "__main__":
    main()
