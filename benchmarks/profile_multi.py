"""Where the time of a table-CAS airspace run goes, stage by stage (issue 10's profile).

    python benchmarks/profile_multi.py [--duration 1000] [--rate 60] [--fusion min]
        [--backend numpy|numba] [--observe numpy|numba] [--table path.npy]
        [hydra overrides ...]

Replays `Airspace.step` with a timer around each stage: take-offs, pair search (k-d tree),
relative states (`observe`), interpolation weights, Q gather (+ weighted sum), fusion,
argmax, steering (turn + move + arrivals) and metrics. The numpy backend times the reference
path's stages separately; the numba backend's fused kernel does weights, gather, fusion and
argmax in one call (reported as one stage). `--observe` picks the relative states' path
apart from the lookups' (default: the backend's, as `Airspace` does; both give the same
arrays bit for bit). Prints seconds, share, us per aircraft-step and pairs per step.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict

import numpy as np

from dac import metrics
from dac.cas import TableCAS, closest_rows, greedy, segment_reduce
from dac.config import compose
from dac.grid import Grid
from dac.mdp import COC, PairwiseModel
from dac.sim.airspace import Airspace
from dac.sim.traffic import observe, sense_pairs
from dac.vi import QTable, table_from_config


def timed_step(sim: Airspace, cas: TableCAS, backend: str, acc: dict,
               observe_backend: str = "numpy") -> int:
    """One airspace step with per-stage timers (same arithmetic as `Airspace.step`)."""
    tick = time.perf_counter
    t = tick()
    sim._take_off()
    n = sim.n
    dest = sim.dest
    speed = np.full(n, sim.speed)
    t1 = tick()
    acc["take-off"] += t1 - t
    pairs = sense_pairs(sim.xy, sim.sensing_range)
    t2 = tick()
    acc["pair search"] += t2 - t1
    obs = observe(sim.xy, sim.heading, speed, dest, pairs, prev_dist=sim.prev_dist, ids=sim.ids,
                  backend=observe_backend)
    t3 = tick()
    acc["relative states"] += t3 - t2
    sim.aircraft_steps += n
    sim.enc_counts += metrics.encounter_counts(obs.counts)
    d = sim.xy[pairs[:, 1]] - sim.xy[pairs[:, 0]]
    close = pairs[np.hypot(d[:, 0], d[:, 1]) < sim.nmac_radius]
    sim.nmac.update(metrics.pair_keys(sim.ids[close[:, 0]], sim.ids[close[:, 1]]))
    t4 = tick()
    acc["metrics"] += t4 - t3
    table = cas.table
    if backend == "numba":
        advisory = cas.advise(obs)
        acc["fused kernel (weights+gather+fusion+argmax)"] += tick() - t4
    else:
        if cas.fusion == "closest":
            has, rows = closest_rows(obs)
            states = obs.states[rows]
        else:
            states = obs.states
        t5 = tick()
        acc["fusion"] += t5 - t4
        if states.shape[0]:
            sub = table._speed_slice(states)
            grid, q = sub if sub is not None else (table.grid, table.q)
            idx, w = grid.interpolants(states if sub is None else states[:, :3], prune=True)
            t6 = tick()
            acc["interpolation weights"] += t6 - t5
            g = q[idx]
            t7 = tick()
            acc["Q gather"] += t7 - t6
            out = np.einsum("mk,mka->ma", w, g)
            out[states[:, 0] > table.grid.rho_max] = table.q_terminal
            t8 = tick()
            acc["weighted sum"] += t8 - t7
        else:
            out = np.empty((0, 6))
            t8 = tick()
        if cas.fusion != "closest":
            ufunc = np.minimum if cas.fusion == "min" else np.add
            has, out = segment_reduce(obs, out, ufunc)
        t9 = tick()
        acc["fusion"] += t9 - t8
        advisory = greedy(has, out)
        acc["argmax"] += tick() - t9
    t10 = tick()
    sim.alert_steps += int(np.count_nonzero(advisory != COC))
    dist_now = obs.dest_dist
    sim.heading = sim.kin.new_headings(sim.xy, sim.heading, dest, advisory)
    sim.xy = sim.kin.move(sim.xy, sim.heading, speed)
    sim.flown = sim.flown + speed * sim.kin.dt
    sim.prev_dist = dist_now
    arrived = np.hypot(*(dest - sim.xy).T) < sim.arrival_radius
    if arrived.any():
        sim.arrived_flown.append(sim.flown[arrived])
        sim.arrived_ids.append(sim.ids[arrived])
        keep = ~arrived
        sim.ids, sim.xy, sim.heading = sim.ids[keep], sim.xy[keep], sim.heading[keep]
        sim.flown, sim.prev_dist = sim.flown[keep], sim.prev_dist[keep]
    acc["steering + arrivals"] += tick() - t10
    sim.t += 1
    return obs.own.shape[0]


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
    cas = TableCAS("profile", table, args.fusion)
    sim = Airspace(cfg, cas)
    acc: dict = defaultdict(float)
    pairs, airborne = [], []
    t0, c0 = time.perf_counter(), time.process_time()
    while sim.t < sim.n_steps:
        airborne.append(sim.n)
        pairs.append(timed_step(sim, cas, args.backend, acc, observe_backend))
    wall = time.perf_counter() - t0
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
