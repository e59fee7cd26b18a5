"""Benchmark: build and solve the pairwise table of an mdp config (default mid3).

Prints states, nnz, build time, time per sweep, sweeps to tolerance, total solve time, peak
memory, bytes a sweep moves, this machine's measured memory bandwidth, and their ratio.

    python benchmarks/speed/bench_vi.py [--reference] [hydra overrides, e.g. mdp=small, \
        backend=numpy]

`--reference` also runs the sweeps the scipy/numpy way (`backend=numpy`'s value iteration) on
the same transition, back to back, and checks that the two Q are equal bit for bit.

Targets (2-core machine): mid3 build + solve < 15 s within 4 GB; fine < 3 min within 12 GB.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import sys
import time

import numpy as np

from dac.core.config import compose
from dac.table.grid import Grid
from dac.table.mdp import N_ACTIONS, PairwiseModel
from dac.table.vi import build_transition, value_iteration


def stream_bandwidth(n_bytes: int = 1 << 30, repeats: int = 5) -> float:
    """Best-of-`repeats` copy bandwidth in bytes/s (read + write)."""
    src = np.ones(n_bytes // 8)
    dst = np.empty_like(src)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t0)
    return 2 * src.nbytes / best


def main(argv: list[str]) -> dict:
    reference = "--reference" in argv
    cfg = compose([a for a in argv if a != "--reference"])
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    t0 = time.perf_counter()
    T = build_transition(grid, model, int(cfg.mdp.solver.chunk_states), progress=False,
                         backend=str(cfg.backend), threads=int(cfg.mdp.solver.threads))
    build_s = time.perf_counter() - t0
    R = model.reward(grid.states()).T.copy()
    solver = cfg.mdp.solver
    args = (T, R, model.discount, float(solver.tolerance), int(solver.max_sweeps), False,
            int(solver.threads))
    q, stats = value_iteration(*args, backend=str(cfg.backend))
    ref = {}
    if reference:
        q_ref, ref_stats = value_iteration(*args, backend="numpy")
        ref = {"reference_sweep_s": round(ref_stats.sweep_s, 4),
               "reference_solve_s": round(ref_stats.solve_s, 2),
               "reference_sweeps": ref_stats.sweeps,
               "q_equal_to_reference": bool(np.array_equal(q, q_ref))}
        del q_ref
    del q
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux
    n = grid.n_states
    # a sweep streams the matrix once, gathers V (cache-resident for these sizes), reads R
    # and the previous Q, writes Q and the new V
    nnz = int(T.nnz)
    sweep_bytes = (T.data.nbytes + T.indices.nbytes + T.indptr.nbytes
                   + 2 * 8 * n + 3 * 8 * N_ACTIONS * n)
    del T
    bandwidth = stream_bandwidth()
    achieved = sweep_bytes / stats.sweep_s
    out = {
        "machine": f"{platform.machine()} cores={os.cpu_count()}",
        "load": os.getloadavg(), "backend": str(cfg.backend),
        "mdp": cfg.mdp.name, "states": n, "nnz": nnz, "build_s": round(build_s, 2),
        "sweep_s": round(stats.sweep_s, 4), "sweeps": stats.sweeps,
        "solve_s": round(stats.solve_s, 2), "build_plus_solve_s": round(build_s + stats.solve_s, 2),
        "peak_mem_gb": round(peak_gb, 2), "bytes_per_sweep_mb": round(sweep_bytes / 1e6, 1),
        "achieved_gb_s": round(achieved / 1e9, 2), "stream_gb_s": round(bandwidth / 1e9, 2),
        "sweep_vs_bandwidth_bound": round(bandwidth / achieved, 2), **ref,
    }
    for k, v in out.items():
        print(f"{k:>26}: {v}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
