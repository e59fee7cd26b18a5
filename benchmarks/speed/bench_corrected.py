"""Seconds per flight hour of the corrected CAS beside No CAS, VICASMulti and MVP (issue 35).

    DAC_OUTPUTS=/tmp/scratch python benchmarks/speed/bench_corrected.py \
        [--rates 20 40 60] [--duration 5000] [--seed 0] [--repeats 1] [--default-table]

One process flies, per rate and repeat, every cell in turn (interleaved, so that a change of
the machine's load falls on all of them alike): No CAS; VICASMulti at its tuned weight
(`--tuned-w-conflict`, the frontier's choice at rates 10-60: docs/results/frontier.md);
VICASMulti at the default weight with `--default-table` (it gridlocks at 40 and 60); MVP;
CorrectedClosest and CorrectedSector each three ways:

- `reference`: the numpy encoding, Q_lo from the table's lookups and the torch forward over
  the k-d tree's pairs and `observe` (`CorrectedCAS.corrected_values`: the default path
  before the compiled one);
- `numba`: the compiled step (`dac.correction.kernels`: sensing, encoding, Q_lo) with the
  torch forward (`backend=numba`): the reference's advisories bit for bit;
- `numba+nn`: the same with the compiled forward (`cas.forward=numba`, the default; the
  other two fly `cas.forward=torch`).

Each CAS is built once (its table loaded, its network loaded or trained once: pass
`--net` overrides of a small training, e.g. the default's 20,000 steps, into a scratch
DAC_OUTPUTS; the speed does not depend on how well it is trained) and warmed up on a
throwaway run (numba's cache load) before any timing. Prints per cell the wall and CPU
seconds, flight hours, mean airborne, seconds per flight hour (wall and CPU) and their ratios
to VICASMulti's at the same rate and repeat, with the load average (1 min)
before the cell.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace

NET = ["correction.dqn.total_steps=20000", "correction.dqn.learning_starts=2000"]


def cells(args) -> list[tuple[str, list[str], str | None]]:
    """(label, overrides, corrected variant) of every cell, in the order they fly."""
    out = [("nocas", ["cas=nocas"], None),
           ("vicas_multi tuned", ["cas=vicas_multi",
                                  f"mdp.reward.w_conflict={args.tuned_w_conflict}"], None)]
    if args.default_table:
        out.append(("vicas_multi default", ["cas=vicas_multi"], None))
    out.append(("mvp", ["cas=mvp"], None))
    for cas in args.corrected:
        for variant in ("reference", "numba", "numba+nn"):
            over = [f"cas={cas}", *args.net]
            over.append("cas.forward=numba" if variant == "numba+nn" else "cas.forward=torch")
            out.append((f"{cas} {variant}", over, variant))
    return out


def build(label, overrides, variant, args):
    cfg = compose([*overrides, f"sim.duration_s={args.duration}", "sim.progress=false",
                   f"seed={args.seed}"])
    cas = make_cas(cfg)
    if variant == "reference":
        cas.backend = "numpy"   # the numpy encoding over the table's (numba) lookups
    warm = Airspace(compose([*overrides, "sim.duration_s=30", "sim.progress=false",
                             "rate=40"]), cas)
    for _ in range(warm.n_steps):
        warm.step()
    return cas


def fly(cas, overrides, rate, args) -> dict:
    reset = getattr(cas, "reset", None)
    if reset is not None:
        reset()
    cfg = compose([*overrides, f"rate={rate}", f"sim.duration_s={args.duration}",
                   "sim.progress=false", f"seed={args.seed}"])
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    sim = Airspace(cfg, cas).run()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    s = sim.summary()
    fh = s["flight_hours"]
    return dict(rate=rate, wall_s=wall, cpu_s=cpu, flight_hours=fh,
                mean_airborne=s["mean_airborne"], wall_per_fh=wall / fh, cpu_per_fh=cpu / fh,
                load=load, nmac_paper=s["nmac_paper"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", nargs="+", type=float, default=[20.0, 40.0, 60.0])
    ap.add_argument("--duration", type=float, default=5000.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--tuned-w-conflict", type=float, default=250.0)
    ap.add_argument("--default-table", action="store_true",
                    help="also VICASMulti at the default weight (gridlocks at 40 and 60)")
    ap.add_argument("--corrected", nargs="+", default=["corrected_closest", "corrected_sector"])
    ap.add_argument("--net", nargs="*", default=NET,
                    help="overrides of the benchmark network's training")
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args()

    plan = cells(args)
    built = {}
    for label, over, variant in plan:
        built[label] = build(label, over, variant, args)
        print(f"built {label}", flush=True)
    rows = []
    print(f"{'cell':32s} {'rate':>4s} {'rep':>3s} {'wall s':>7s} {'cpu s':>6s} {'fh':>6s} "
          f"{'airb':>5s} {'wall/fh':>8s} {'cpu/fh':>7s} {'x cpu':>6s} {'x wall':>6s} {'load':>5s}")
    for rate in args.rates:
        for rep in range(args.repeats):
            done = []
            for label, over, _ in plan:
                r = fly(built[label], over, rate, args)
                r.update(cell=label, repeat=rep)
                done.append(r)
            base = next(r for r in done if r["cell"] == "vicas_multi tuned")
            for r in done:
                for clock in ("cpu", "wall"):
                    r[f"ratio_{clock}_to_vicas"] = r[f"{clock}_per_fh"] / base[f"{clock}_per_fh"]
                rows.append(r)
                print(f"{r['cell']:32s} {rate:4g} {rep:3d} {r['wall_s']:7.2f} {r['cpu_s']:6.2f} "
                      f"{r['flight_hours']:6.1f} {r['mean_airborne']:5.0f} "
                      f"{r['wall_per_fh']:8.4f} {r['cpu_per_fh']:7.4f} "
                      f"{r['ratio_cpu_to_vicas']:6.2f} {r['ratio_wall_to_vicas']:6.2f} "
                      f"{r['load']:5.2f}", flush=True)
    print(f"load at the end {os.getloadavg()}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
