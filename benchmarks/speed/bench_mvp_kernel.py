"""The compiled MVP step (`dac.cas.kernels_mvp.mvp_step`) alone on a gridlocked state: MVP flown
`--steps` steps into a rate-60 airspace, then the kernel timed on that state as flown
(past_cpa), without the memory (no_conflict), and with no conflicts either (a 1 m zone, no
look-ahead: the cell scan, range test and body-frame rotation alone).

    python benchmarks/speed/bench_mvp_kernel.py [--rate 60] [--seed 1] [--steps 2500] [--repeat 20]

Prints aircraft, directed pairs, memory size, and CPU ms per call of each variant.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from dac.cas.base import make_cas
from dac.cas.kernels_mvp import NO_CONFLICT, PAST_CPA, mvp_step
from dac.core.config import compose
from dac.sim.airspace import Airspace


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=2500)
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    cfg = compose([f"rate={args.rate:g}", f"seed={args.seed}", "cas=mvp",
                   f"sim.duration_s={args.steps + 10}"])
    sim = Airspace(cfg, make_cas(cfg))
    for _ in range(args.steps):
        sim.step()
    cas, n = sim.cas, sim.n
    order = np.argsort(cas._keys)
    keys, kxy = cas._keys[order], np.ascontiguousarray(cas._xy[order])
    speed = np.full(n, sim.speed)
    tol = float(speed.max()) * cas.dt * cas.continuity

    def call(resume, radius, lookahead):
        return mvp_step(sim.xy, sim.heading, speed, sim.ids, np.zeros(n), sim.sensing_range,
                        sim.nmac_radius, radius, lookahead, cas.factor, cas.headon_dcpa,
                        cas.tcpa_floor, resume, cas.bounce, tol, keys, kxy,
                        numba.get_num_threads())

    variants = {"as flown (past_cpa)": (PAST_CPA, cas.radius, cas.lookahead_s),
                "no memory (no_conflict)": (NO_CONFLICT, cas.radius, cas.lookahead_s),
                "scan + rotation only": (NO_CONFLICT, 1.0, 0.0)}
    out = call(*variants["as flown (past_cpa)"])
    pairs = int(out[0].sum())
    print(f"t={sim.t} s aircraft={n} directed pairs={pairs} memory={keys.size} "
          f"conflicts={len(out[8])} load={os.getloadavg()}")
    for name, v in variants.items():
        call(*v)
        c0 = time.process_time()
        for _ in range(args.repeat):
            call(*v)
        ms = (time.process_time() - c0) / args.repeat * 1e3
        print(f"{name}: {ms:.2f} ms CPU per step, {ms * 1e6 / max(pairs, 1):.0f} ns per pair")


if __name__ == "__main__":
    main()
