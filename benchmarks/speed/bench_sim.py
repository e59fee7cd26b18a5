"""Time the airspace simulator (SPEC section 4) per CAS and as the traffic grows.

    python benchmarks/speed/bench_sim.py  # every table CAS at every rate, 5000 s
    python benchmarks/speed/bench_sim.py --mdp small --duration 1000 --cas nocas vicas_multi
    python benchmarks/speed/bench_sim.py --backend numpy      # the plain numpy reference path

Prints, for each CAS and take-off rate, the wall time of one run and aircraft-steps per
second; then the cost per aircraft-step with 100, 1,000 and 10,000 aircraft airborne at the
same density (a larger square), where only the step itself is timed (no take-offs). Targets
(2-core machine, one process): 5000 s at rate 60 under 10 s for No CAS and under 30 s for
VICASMulti, every table CAS at every rate under 15 s; the cost per aircraft-step at 10,000
within 2x of that at 100. Peak memory (max RSS of the process) is printed at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import numpy as np

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace, draw_traffic


def run_cell(cas_name, rate, duration, mdp, seed=0, backend="numba"):
    cfg = compose([f"cas={cas_name}", f"rate={rate}", f"sim.duration_s={duration}",
                   f"mdp={mdp}", f"seed={seed}", f"backend={backend}"])
    cas = make_cas(cfg)  # table load/solve outside the timing
    t0 = time.perf_counter()
    sim = Airspace(cfg, cas).run()
    wall = time.perf_counter() - t0
    s = sim.summary()
    return dict(cas=cas_name, rate=rate, duration_s=duration, wall_s=wall,
                aircraft_steps=sim.aircraft_steps,
                aircraft_steps_per_s=sim.aircraft_steps / wall,
                mean_airborne=s["mean_airborne"], route_len_norm=s["route_len_norm"],
                nmac_paper=s["nmac_paper"])


def scaling(cas_name, n_airborne, density_per_km2, steps, mdp, seed=0, backend="numba"):
    """Cost per aircraft-step with `n_airborne` aircraft spread at a fixed density."""
    side = 1000.0 * np.sqrt(n_airborne / density_per_km2)
    cfg = compose([f"cas={cas_name}", f"mdp={mdp}", f"sim.square_m={side}",
                   f"sim.n_initial={n_airborne}", f"seed={seed}", f"backend={backend}"])
    cas = make_cas(cfg)
    traffic = draw_traffic(cfg.sim, 0.0, seed, steps + 5)
    sim = Airspace(cfg, cas, traffic)
    for _ in range(5):  # warm-up (caches, first allocation)
        sim.step()
    done = sim.aircraft_steps
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - t0
    per = wall / (sim.aircraft_steps - done)
    return dict(cas=cas_name, airborne=n_airborne, side_km=side / 1000,
                us_per_aircraft_step=1e6 * per, wall_s=wall)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cas", nargs="+",
                    default=["nocas", "vicas_closest", "vicas_multi", "vicas_sum"])
    ap.add_argument("--rates", nargs="+", type=float, default=[5.0, 10.0, 20.0, 40.0, 60.0])
    ap.add_argument("--backend", default="numba", choices=("numba", "numpy"))
    ap.add_argument("--duration", type=float, default=5000.0)
    ap.add_argument("--mdp", default="mid3")
    ap.add_argument("--scale", nargs="+", type=int, default=[100, 1000, 10000])
    ap.add_argument("--scale-cas", nargs="*", default=["nocas", "vicas_multi"])
    ap.add_argument("--density", type=float, default=1.8,
                    help="aircraft per km^2 (No CAS at rate 60 on 10 km: ~180 airborne)")
    ap.add_argument("--scale-steps", type=int, default=30)
    ap.add_argument("--skip-runs", action="store_true")
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args()

    rows = []
    if not args.skip_runs:
        print(f"{'cas':14s} {'rate':>5s} {'wall s':>8s} {'ac-steps':>10s} {'ac-steps/s':>11s} "
              f"{'airborne':>9s} {'route':>6s} {'nmac':>7s}")
        for cas_name in args.cas:
            for rate in args.rates:
                r = run_cell(cas_name, rate, args.duration, args.mdp, backend=args.backend)
                rows.append(r)
                print(f"{r['cas']:14s} {rate:5g} {r['wall_s']:8.2f} {r['aircraft_steps']:10d} "
                      f"{r['aircraft_steps_per_s']:11.0f} {r['mean_airborne']:9.1f} "
                      f"{r['route_len_norm']:6.3f} {r['nmac_paper']:7.2f}", flush=True)
    print(f"\n{'cas':14s} {'airborne':>9s} {'side km':>8s} {'us/ac-step':>11s} {'x of first':>11s}")
    for cas_name in args.scale_cas:
        base = None
        for n in args.scale:
            r = scaling(cas_name, n, args.density, args.scale_steps, args.mdp,
                        backend=args.backend)
            base = base or r["us_per_aircraft_step"]
            r["ratio_to_first"] = r["us_per_aircraft_step"] / base
            rows.append(r)
            print(f"{cas_name:14s} {n:9d} {r['side_km']:8.1f} {r['us_per_aircraft_step']:11.2f} "
                  f"{r['ratio_to_first']:11.2f}", flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux
    print(f"\nbackend={args.backend} peak memory {peak:.2f} GB; load {os.getloadavg()}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
