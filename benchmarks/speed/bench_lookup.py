"""Cost of one pair lookup (Q-table interpolation + fusion) against a measured gather bound.

    python benchmarks/speed/bench_lookup.py [--aircraft 2000] [--repeats 30]
        [--q-dtype float64|float32] [hydra overrides]

The pairs are those of one dense airspace snapshot: `--aircraft` aircraft uniform in the
10 km square, all at the cruise speed, every pair within the sensing range. Timed:
CPU time of this thread, best of `--repeats` (wall clock also printed), ns per pair:

- numba fused: `QTable.fused_advice` (interpolation -> min over intruders -> argmax);
- numba rows: `QTable.q_values` on the compiled path (interpolated rows only);
- numpy reference: `TableCAS.advise` with `backend=numpy`;
- gather bound: a compiled loop that reads exactly the table rows a lookup reads (the same
  vertex indices, precomputed) and forms the same weighted sums, with nothing else: the
  memory traffic and arithmetic that any lookup of these states must do. The ratio
  "fused / bound" is the figure of merit (target: within 3x).

`--q-dtype` stores the table as `cas.q_dtype` does (float32: the tables of every row above,
the gather bound's included, are float32; weights and sums stay float64). `--speeds random`
gives each aircraft its own speed, so the lookups read the whole 5-axis table instead of the
cache-resident speed sub-table. With float32 one more row: the gather bound computed in
float32 throughout (float32 weights and sums), for comparison only.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from numba import njit

from dac.cas.base import TableCAS
from dac.core.config import compose
from dac.sim.traffic import observe, sense_pairs
from dac.table.vi import Q_DTYPES, QTable, table_from_config


@njit(cache=True)
def gather_bound(q, idx, w):
    """Weighted sum of the rows q[idx[p, :]] for every pair p (the lookup's data movement),
    in the precision of the weights `w`: float64 weights give float64 sums whatever the
    table's dtype (what the kernels do); float32 weights on a float32 table give a float32
    lookup throughout (what a lookup would cost in float32 arithmetic)."""
    m, k = idx.shape
    out = np.empty((m, q.shape[1]), w.dtype)
    for p in range(m):
        a0 = a1 = a2 = a3 = a4 = a5 = w[p, 0] - w[p, 0]   # a zero of the weights' dtype
        for j in range(k):
            r = idx[p, j]
            wj = w[p, j]
            a0 += wj * q[r, 0]
            a1 += wj * q[r, 1]
            a2 += wj * q[r, 2]
            a3 += wj * q[r, 3]
            a4 += wj * q[r, 4]
            a5 += wj * q[r, 5]
        out[p, 0], out[p, 1], out[p, 2] = a0, a1, a2
        out[p, 3], out[p, 4], out[p, 5] = a3, a4, a5
    return out


def best_ns(f, repeats: int, m: int) -> tuple[float, float]:
    """(CPU, wall) ns per pair, each the best of `repeats` calls. CPU time (this thread's)
    is the figure to compare on a loaded machine: a call longer than the scheduler's time
    slice is preempted, which inflates its wall time but not its CPU time."""
    f()  # compile / warm caches
    cpu = wall = np.inf
    for _ in range(repeats):
        c0, t0 = time.thread_time(), time.perf_counter()
        f()
        cpu = min(cpu, time.thread_time() - c0)
        wall = min(wall, time.perf_counter() - t0)
    return 1e9 * cpu / m, 1e9 * wall / m


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--q-dtype", default="float64", choices=Q_DTYPES,
                    help="storage of the Q table for the lookups (cas.q_dtype)")
    ap.add_argument("--speeds", default="cruise", choices=("cruise", "random"),
                    help="cruise: every aircraft at sim.speed (the 3-axis sub-table, as the "
                         "airspace); random: uniform over the speed axis (the whole table)")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cfg = compose(args.overrides)
    table = table_from_config(cfg, progress=False)
    ref = QTable(table.grid, table.model, table.q, backend="numpy", q_dtype=args.q_dtype)
    fast = QTable(table.grid, table.model, table.q, backend="numba", q_dtype=args.q_dtype)
    rng = np.random.default_rng(0)
    n = args.aircraft
    xy = rng.uniform(0.0, float(cfg.sim.square_m), size=(n, 2))
    heading = rng.uniform(0.0, 2 * np.pi, n)
    if args.speeds == "cruise":
        speed = np.full(n, float(cfg.sim.speed))
    else:   # each aircraft its own speed over the table's speed axis: the 5-axis path
        v = table.grid.axes[3]
        speed = rng.uniform(v.lo, v.hi, n)
    obs = observe(xy, heading, speed, xy, sense_pairs(xy, float(cfg.sim.sensing_range)))
    m = obs.states.shape[0]
    sub = fast._speed_slice(obs.states)
    grid, q = sub if sub is not None else (fast.grid, fast.q)
    pts = obs.states[:, :3] if sub is not None else obs.states
    idx, w = grid.interpolants(pts, prune=True)
    ref_cas = TableCAS("ref", ref, "min")
    rows = {
        "numba fused (lookup+min+argmax)": best_ns(
            lambda: fast.fused_advice(obs.states, obs.starts, obs.counts, "min"),
            args.repeats, m),
        "numba rows (lookup only)": best_ns(lambda: fast.q_values(obs.states), args.repeats, m),
        "numpy reference (advise)": best_ns(lambda: ref_cas.advise(obs),
                                            max(3, args.repeats // 5), m),
        "gather bound": best_ns(lambda: gather_bound(q, idx, w), args.repeats, m),
    }
    if q.dtype == np.float32:
        w32 = w.astype(np.float32)
        rows["gather, float32 weights+sums"] = best_ns(lambda: gather_bound(q, idx, w32),
                                                        args.repeats, m)
    bound = rows["gather bound"][0]
    print(f"mdp={cfg.mdp.name} q_dtype={q.dtype} speeds={args.speeds} pairs={m} "
          f"vertices/pair={idx.shape[1]} "
          f"sub-table={'yes' if sub is not None else 'no'} ({q.nbytes / 1e6:.1f} MB; "
          f"whole table {fast.q.nbytes / 1e6:.1f} MB) "
          f"load={os.getloadavg()}")
    for name, (cpu, wall) in rows.items():
        print(f"{name:>34}: {cpu:8.1f} ns/pair CPU ({cpu / bound:5.2f}x bound), "
              f"{wall:8.1f} wall")
    if q.dtype == np.float32:
        # error against the float64 gather of the float64 table, relative to max |Q|
        sub64 = table._speed_slice(obs.states)
        exact = gather_bound(sub64[1] if sub64 is not None else table.q, idx, w)
        scale = np.abs(exact).max()
        for name, got in (("float32 table, float64 sums", gather_bound(q, idx, w)),
                          ("float32 throughout", gather_bound(q, idx, w32))):
            print(f"{'max |error| / max |Q|':>34}: {np.abs(got - exact).max() / scale:.1e} "
                  f"({name})")


if __name__ == "__main__":
    main()
