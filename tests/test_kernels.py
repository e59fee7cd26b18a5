"""The compiled kernels (dac.kernels) against the plain numpy reference path.

Both backends must give the same Q rows up to float rounding, the same advisories wherever
the reference's best two actions are not tied (gap above 1e-9 of the row's scale), and the
same sparse transition.
"""

import numpy as np
import pytest

from dac.cas import TableCAS
from dac.config import ConfigError, compose
from dac.grid import Grid
from dac.mdp import COC, PairwiseModel
from dac.sim.airspace import Airspace
from dac.sim.traffic import observe
from dac.vi import QTable, build_transition, check_backend

pytest.importorskip("numba")

# a grid with every axis live (speed axes of 3 nodes) and a table of random values: no ties
SPEED_GRID = ["mdp.grid.rho.n=9", "mdp.grid.theta.n=8", "mdp.grid.psi.n=7",
              "mdp.grid.v_own.n=3", "mdp.grid.v_int.n=3"]


def random_table(cfg, backend, seed=0):
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    q = np.random.default_rng(seed).normal(size=(grid.n_states, 6))
    return QTable(grid, model, q, backend=backend)


def random_states(rng, m, rho_max, speeds=(40.0, 60.0)):
    """States on and off the grid: ranges beyond rho_max, angles outside [0, 2pi), nodes."""
    s = np.column_stack([
        rng.uniform(-50.0, 1.2 * rho_max, m), rng.uniform(-7.0, 13.0, m),
        rng.uniform(-7.0, 13.0, m), rng.uniform(speeds[0] - 5, speeds[1] + 5, m),
        rng.uniform(*speeds, m)])
    s[: m // 4, 0] = np.round(s[: m // 4, 0] / 225.0) * 225.0          # rho on nodes
    s[m // 4: m // 2, 1] = np.round(s[m // 4: m // 2, 1] / (np.pi / 4)) * (np.pi / 4)
    s[: m // 8, 3:] = 50.0                                            # speeds on a node
    return s


def not_tied(q, rel=1e-9):
    top = np.sort(q, axis=1)
    return top[:, -1] - top[:, -2] > rel * np.maximum(1.0, np.abs(top[:, -1]))


@pytest.mark.parametrize("overrides", [SPEED_GRID, ["mdp=small"]])
def test_q_rows_match_reference(overrides):
    cfg = compose(overrides)
    fast, ref = random_table(cfg, "numba"), random_table(cfg, "numpy")
    rng = np.random.default_rng(1)
    states = random_states(rng, 4000, fast.grid.rho_max)
    np.testing.assert_allclose(fast.q_values(states), ref.q_values(states), rtol=0, atol=1e-12)
    # every state on one speed node: the 3-axis sub-table path of both backends
    same = states.copy()
    same[:, 3:] = 50.0
    np.testing.assert_allclose(fast.q_values(same), ref.q_values(same), rtol=0, atol=1e-12)
    assert (fast.q_values(same[same[:, 0] > fast.grid.rho_max]) == fast.q_terminal).all()


def random_obs(rng, n, square, speeds):
    xy = rng.uniform(0, square, size=(n, 2))
    heading = rng.uniform(0, 2 * np.pi, n)
    i, j = np.triu_indices(n, 1)
    return observe(xy, heading, speeds, rng.uniform(0, square, size=(n, 2)),
                   np.stack([i, j], 1), sensing_range=1000.0)


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
@pytest.mark.parametrize("speeds", ["node", "random"])
def test_fused_advice_matches_reference(fusion, speeds):
    cfg = compose(SPEED_GRID)
    fast = TableCAS("x", random_table(cfg, "numba"), fusion)
    ref = TableCAS("x", random_table(cfg, "numpy"), fusion)
    rng = np.random.default_rng(2)
    for _ in range(20):
        n = 60
        v = np.full(n, 50.0) if speeds == "node" else rng.uniform(40.0, 60.0, n)
        obs = random_obs(rng, n, 3000.0, v)
        has, q = ref.fused_q(obs)
        fused, adv = fast.table.fused_advice(obs.states, obs.starts, obs.counts, fusion)
        np.testing.assert_allclose(fused[has], q, rtol=0, atol=1e-12)
        assert (adv[~has] == COC).all()
        ok = np.zeros(n, bool)
        ok[np.flatnonzero(has)[not_tied(q)]] = True
        assert ok.sum() > 0.9 * has.sum()
        np.testing.assert_array_equal(fast.advise(obs)[ok], ref.advise(obs)[ok])
        np.testing.assert_array_equal(fast.advise(obs)[~has], ref.advise(obs)[~has])


def test_closest_picks_the_nearest_intruder_by_hand():
    cfg = compose(SPEED_GRID)
    table = random_table(cfg, "numba")
    # aircraft 0 senses intruders at 700 m, 300 m and 300 m: the first 300 m row is used
    states = np.array([[700.0, 1.0, 2.0, 50.0, 50.0], [300.0, 0.3, 4.0, 50.0, 50.0],
                       [300.0, 5.0, 1.0, 50.0, 50.0]])
    fused, adv = table.fused_advice(states, np.array([0, 3]), np.array([3, 0]), "closest")
    expect = table.q_values(states[1:2])[0]
    np.testing.assert_allclose(fused[0], expect, atol=1e-15)
    assert adv[0] == int(np.argmax(expect)) and adv[1] == COC


def test_airspace_runs_identical_on_both_backends(small_table):
    """Lock-step airspace runs (dense traffic, solved small table): the same advisory of
    every aircraft at every step, so the same trajectories."""
    cfg = compose(["mdp=small", "rate=60", "sim.duration_s=150", "sim.n_initial=300",
                   "sim.square_m=6000"])
    runs = {}
    for backend in ("numba", "numpy"):
        table = QTable(small_table.grid, small_table.model, small_table.q, backend=backend)
        runs[backend] = Airspace(cfg, TableCAS("vicas_multi", table, "min"))
    a, b = runs["numba"], runs["numpy"]
    alerts = 0
    while a.t < a.n_steps:
        ia, ib = a.step(), b.step()
        assert ia == ib
        np.testing.assert_array_equal(a.heading, b.heading)
        alerts += ia.alerts
    assert alerts > 100  # the table did steer
    assert a.summary() == b.summary()


@pytest.mark.parametrize("overrides", [["mdp=small"], SPEED_GRID])
def test_transition_build_matches_reference(overrides):
    cfg = compose(overrides)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    fast = build_transition(grid, model, 1000, progress=False, backend="numba", threads=2)
    ref = build_transition(grid, model, 1000, progress=False, backend="numpy")
    ref.sort_indices()
    np.testing.assert_array_equal(fast.indptr, ref.indptr)
    np.testing.assert_array_equal(fast.indices, ref.indices)
    np.testing.assert_allclose(fast.data, ref.data, rtol=0, atol=1e-14)
    # rows are sub-stochastic: the missing mass went to the terminal state
    assert fast.sum(axis=1).max() <= 1.0 + 1e-12


def test_bad_backend_names_the_key():
    with pytest.raises(ConfigError, match="backend='cuda'.*numba, numpy"):
        check_backend("cuda")


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
def test_ties_go_to_the_lowest_action_like_argmax(fusion):
    """A table whose rows tie between WR and WL (and a constant one): np.argmax's rule."""
    cfg = compose(SPEED_GRID)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    q = np.tile([0.0, 2.0, 1.0, 2.0, 0.0, -1.0], (grid.n_states, 1))
    states = np.array([[500.0, 1.0, 2.0, 45.0, 55.0], [900.0, 3.0, 0.5, 50.0, 50.0]])
    for table_q, expect in ((q, 1), (np.zeros_like(q), 0)):
        fast = QTable(grid, model, table_q, backend="numba")
        _, adv = fast.fused_advice(states, np.array([0]), np.array([2]), fusion)
        ref = QTable(grid, model, table_q, backend="numpy")
        assert adv[0] == expect == int(np.argmax(ref.q_values(states[:1])[0]))
