"""Guards of value iteration (both sweep backends against a brute-force solve), the table
cache (reuse, rebuild of a damaged artifact, the `backend` key) and the table's lookups."""

from __future__ import annotations

import itertools
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from dac.core.config import compose
from dac.table.mdp import N_ACTIONS
from dac.table.vi import QTable, table_from_config, value_iteration

GAMMA = 0.9


def tiny_mdp(n=3, seed=5):
    """A random MDP over n states: T (6 n, n) sub-stochastic (the missing mass is the
    absorbing 0-value terminal), rewards R (6, n) in [-1, 0]."""
    rng = np.random.default_rng(seed)
    P = rng.random((N_ACTIONS, n, n))
    P *= rng.uniform(0.3, 1.0, (N_ACTIONS, n, 1)) / P.sum(axis=2, keepdims=True)
    R = -rng.random((N_ACTIONS, n))
    return P, R


def brute_force_q(P, R):
    """Q* from every deterministic policy's exact value (V = (I - gamma P_pi)^-1 R_pi):
    V* is their element-wise maximum; Q* = R + gamma P V*."""
    n = R.shape[1]
    best = np.full(n, -np.inf)
    for pi in itertools.product(range(N_ACTIONS), repeat=n):
        rows = np.arange(n)
        v = np.linalg.solve(np.eye(n) - GAMMA * P[pi, rows], R[pi, rows])
        best = np.maximum(best, v)
    return R + GAMMA * np.einsum("asj,j->as", P, best)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("threads", [1, 2])
def test_value_iteration_converges_to_the_brute_force_q(backend, threads):
    """Both sweep backends, serial and split over threads, reach Q* of a 3-state MDP
    (solved exactly over all 6^3 policies) within the tolerance's bound tol / (1 - gamma)."""
    P, R = tiny_mdp()
    T = sp.csr_matrix(P.reshape(N_ACTIONS * P.shape[1], P.shape[2]))
    tol = 1e-12
    Q, stats = value_iteration(T, R, GAMMA, tol, 2000, progress=False, threads=threads,
                               backend=backend)
    assert stats.residual < tol and stats.sweeps == len(stats.residuals) > 20
    np.testing.assert_allclose(Q, brute_force_q(P, R), rtol=0, atol=tol / (1 - GAMMA) + 1e-12)


def test_table_meta_carries_the_solve_info(small_table):
    """The table's meta is the artifact's solve info plus cached/path (dac.solve prints it);
    a table made without meta has an empty dict."""
    meta = small_table.meta
    assert meta["states"] == small_table.grid.n_states
    assert meta["sweeps"] > 0 and Path(meta["path"]).exists()
    bare = QTable(small_table.grid, small_table.model, small_table.q)
    assert bare.meta == {}


def test_cached_table_is_reused(small_table, small_cfg):
    """A second load of the same mdp finds the cached artifact: cached, same file, same Q."""
    again = table_from_config(small_cfg, progress=False)
    assert again.meta["cached"] is True
    assert again.meta["path"] == small_table.meta["path"]
    np.testing.assert_array_equal(again.q, small_table.q)


def test_backend_key_picks_the_table_backend(small_table, small_outputs):
    """`backend=numpy` gives a numpy-lookup table (from the same cached artifact); a config
    without the `backend` key (`~backend`) gives numba."""
    numpy_cfg = compose(["mdp=small", f"paths.outputs={small_outputs}", "backend=numpy"])
    table = table_from_config(numpy_cfg, progress=False)
    assert table.backend == "numpy" and table.meta["cached"] is True
    bare_cfg = compose(["mdp=small", f"paths.outputs={small_outputs}", "~backend"])
    assert "backend" not in bare_cfg
    assert table_from_config(bare_cfg, progress=False).backend == "numba"


def _damage_garbage(path):
    path.write_bytes(b"not an npz file")


def _damage_shape(path):
    np.savez(path, q=np.zeros((3, N_ACTIONS)), info="{}")


def _damage_nan(path):
    with np.load(path) as data:
        q, info = data["q"].copy(), str(data["info"])
    q[7, 2] = np.nan
    np.savez(path, q=q, info=info)


def _damage_no_info(path):
    with np.load(path) as data:
        q = data["q"].copy()
    np.savez(path, q=q)


def test_damaged_cached_table_is_rebuilt(small_table, tmp_path):
    """A copy of the solved artifact in a fresh cache is reused; once damaged (not an npz,
    wrong shape, a NaN, no info) it is rebuilt, not trusted: cached False, the solved Q."""
    cfg = compose(["mdp=small", f"paths.outputs={tmp_path}"])
    src = Path(small_table.meta["path"])
    dst = tmp_path / "artifacts" / src.parent.name / src.name
    dst.parent.mkdir(parents=True)
    shutil.copyfile(src, dst)
    reused = table_from_config(cfg, progress=False)
    assert reused.meta["cached"] is True and reused.meta["path"] == str(dst)
    for damage in (_damage_garbage, _damage_shape, _damage_nan, _damage_no_info):
        shutil.copyfile(src, dst)
        damage(dst)
        rebuilt = table_from_config(cfg, progress=False)
        assert rebuilt.meta["cached"] is False, damage.__name__
        np.testing.assert_allclose(rebuilt.q, small_table.q, rtol=0, atol=1e-12)
        assert table_from_config(cfg, progress=False).meta["cached"] is True


def test_numpy_lookup_beyond_range_is_the_terminal_row(small_table):
    """The numpy lookup gives the terminal state's Q (its one-step reward) beyond rho_max,
    and the numba lookup's rows inside it."""
    ref = QTable(small_table.grid, small_table.model, small_table.q, backend="numpy")
    s = np.array([[5000.0, 1.0, 2.0, 50.0, 50.0], [400.0, 0.3, 3.0, 50.0, 50.0],
                  [1800.5, 0.0, 0.0, 50.0, 50.0]])
    out = ref.q_values(s)
    np.testing.assert_array_equal(out[[0, 2]], np.tile(small_table.model.terminal_reward(),
                                                       (2, 1)))
    np.testing.assert_allclose(out[1], small_table.q_values(s[1:2])[0], rtol=0, atol=1e-12)


def test_one_kernel_airspace_advice_fuses_two_intruders(small_table):
    """Ownship A at the origin flying east; B 400 m ahead flying west, C 700 m to its left
    flying south. A's pairwise states, worked by hand: B [400, 0, pi, 50, 50], C [700, pi/2,
    3 pi/2, 50, 50]. The one-kernel step gives A, per fusion, the element-wise minimum of
    the two table rows (min), their sum (sum) or B's row (closest), and its argmax."""
    xy = np.array([[0.0, 0.0], [400.0, 0.0], [0.0, 700.0]])
    heading = np.array([0.0, np.pi, -np.pi / 2])
    q_b, q_c = small_table.q_values(np.array([[400.0, 0.0, np.pi, 50.0, 50.0],
                                              [700.0, np.pi / 2, 1.5 * np.pi, 50.0, 50.0]]))
    want = {"min": np.minimum(q_b, q_c), "sum": q_b + q_c, "closest": q_b}
    assert not np.allclose(want["min"], want["sum"])
    for fusion, row in want.items():
        counts, close, fused, adv, nearest = small_table.airspace_advice(
            xy, heading, np.full(3, 50.0), 1000.0, 150.0, fusion)
        np.testing.assert_array_equal(counts, [2, 2, 2])
        assert nearest[0] == 1 and close.shape[0] == 0
        np.testing.assert_allclose(fused[0], row, rtol=1e-9, atol=1e-12, err_msg=fusion)
        assert adv[0] == np.argmax(row)


TINY_GRID = ["mdp.grid.rho.n=5", "mdp.grid.theta.n=6", "mdp.grid.psi.n=6"]


def test_solve_info_has_every_documented_timing(tmp_path):
    """The table's solve info, which `python -m dac.solve` prints (docs/use/commands.md: states,
    nnz, sweeps, residual, build_s, solve_s, sweep_s, cached, path), has a value for every
    key: the timings are positive seconds that fit inside the wall time of the solve,
    sweep_s is solve_s per sweep; a second load reads the same info from the artifact."""
    import time

    keys = ("states", "nnz", "sweeps", "residual", "build_s", "solve_s", "sweep_s", "cached",
            "path")
    cfg = compose(["mdp=small", f"paths.outputs={tmp_path}", *TINY_GRID])
    t0 = time.perf_counter()
    first = table_from_config(cfg, progress=False).meta
    wall = time.perf_counter() - t0
    assert set(keys) <= set(first), sorted(first)
    assert first["states"] == 5 * 6 * 6 and first["cached"] is False
    assert 0 < first["build_s"] and 0 < first["solve_s"]
    assert first["build_s"] + first["solve_s"] <= wall
    assert first["sweep_s"] == pytest.approx(first["solve_s"] / first["sweeps"], rel=1e-12)
    again = table_from_config(cfg, progress=False).meta
    assert again["cached"] is True
    assert {k: again[k] for k in keys if k != "cached"} == \
        {k: first[k] for k in keys if k != "cached"}


def test_compiled_transition_keeps_the_reference_int32_indices():
    """The compiled build stores T's column indices and row pointers in the same 4-byte ints
    as the numpy reference build (half the index bytes of int64: the transition's memory,
    `transition_bytes` in the solve info)."""
    from dac.table.grid import Grid
    from dac.table.mdp import PairwiseModel
    from dac.table.vi import build_transition

    cfg = compose(["mdp=small", *TINY_GRID])
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    fast = build_transition(grid, model, 64, progress=False, backend="numba", threads=2)
    ref = build_transition(grid, model, 64, progress=False, backend="numpy")
    assert ref.indices.dtype == np.int32 and ref.indptr.dtype == np.int32
    assert fast.indices.dtype == ref.indices.dtype
    assert fast.indptr.dtype == ref.indptr.dtype
    assert fast.nnz == ref.nnz and fast.indices.nbytes == ref.indices.nbytes


def test_speed_sub_tables_are_picked_per_speed_pair(tmp_path):
    """The node pair of a speed pair is remembered; each pair still gets its own sub-table:
    on-node pairs in any order give the full 5-axis interpolation, an off-node pair none."""
    cfg = compose(["mdp=small", f"paths.outputs={tmp_path}", *TINY_GRID,
                   "mdp.grid.v_own.min=40", "mdp.grid.v_own.max=60", "mdp.grid.v_own.n=3",
                   "mdp.grid.v_int.min=40", "mdp.grid.v_int.max=60", "mdp.grid.v_int.n=3"])
    table = table_from_config(cfg, progress=False)
    rng = np.random.default_rng(2)
    s = np.column_stack([rng.uniform(0, 1500, 40), rng.uniform(0, 6.28, 40),
                         rng.uniform(0, 6.28, 40), np.zeros(40), np.zeros(40)])
    for v_own, v_int in [(40.0, 50.0), (50.0, 40.0), (40.0, 50.0), (50.0, 50.0), (50.0, 40.0)]:
        s[:, 3], s[:, 4] = v_own, v_int
        assert table._speed_slice(s) is not None
        idx, w = table.grid.interpolants(s)     # the 5-axis interpolation, by the grid alone
        np.testing.assert_allclose(table.q_values(s), np.einsum("mk,mka->ma", w, table.q[idx]),
                                   rtol=1e-12)
    s[:, 3] = 45.0
    assert table._speed_slice(s) is None and table._speed_slice(s) is None
