"""Benchmark: build and solve the pairwise table of an mdp config (default mid3).

Prints states, nnz, build time, time per sweep, sweeps to tolerance, total solve time, peak
memory, bytes a sweep moves, this machine's measured memory bandwidth, and their ratio.

    python benchmarks/bench_vi.py [hydra overrides, e.g. mdp=small, mdp=fine, backend=numpy]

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

from dac.config import compose
from dac.grid import Grid
from dac.mdp import N_ACTIONS, PairwiseModel
from dac.vi import build_transition, value_iteration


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


def main(overrides: list[str]) -> dict:
    cfg = compose(overrides)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    t0 = time.perf_counter()
    T = build_transition(grid, model, int(cfg.mdp.solver.chunk_states), progress=False,
                         backend=str(cfg.backend), threads=int(cfg.mdp.solver.threads))
    build_s = time.perf_counter() - t0
    R = model.reward(grid.states()).T.copy()
    _, stats = value_iteration(T, R, model.discount, float(cfg.mdp.solver.tolerance),
                               int(cfg.mdp.solver.max_sweeps), progress=False,
                               threads=int(cfg.mdp.solver.threads))
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux
    n = grid.n_states
    # a sweep streams the matrix once, reads V (gathered, cache-resident for these sizes)
    # and R, and writes Q
    nnz = int(T.nnz)
    sweep_bytes = (T.data.nbytes + T.indices.nbytes + T.indptr.nbytes
                   + 8 * n + 2 * 8 * N_ACTIONS * n)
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
        "sweep_vs_bandwidth_bound": round(bandwidth / achieved, 2),
    }
    for k, v in out.items():
        print(f"{k:>26}: {v}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
