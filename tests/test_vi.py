"""The solved small table: Bellman residual, mirror symmetry, sanity of advisories."""

import numpy as np

from dac.core.geometry import wrap_2pi
from dac.table.mdp import ACTION_NAMES, COC

SR, WR, MAINTAIN, WL, SL = range(5)


def test_bellman_residual_independent_of_solver(small_table, small_cfg):
    # recompute one Bellman backup from the model and the table's own interpolated values,
    # without the sparse transition the solver used
    table = small_table
    model = table.model
    states = table.grid.states()
    rng = np.random.default_rng(1)
    pick = rng.choice(len(states), size=400, replace=False)
    s = states[pick]
    R = model.reward(s)
    backup = np.empty_like(R)
    for a in range(6):
        nxt, terminal = model.next_states(s, a)
        # the value of a successor is the interpolation of V = max_a Q over the grid
        v = table.grid.interpolate(table.q.max(axis=1), nxt.reshape(-1, 5)).reshape(nxt.shape[:2])
        v = np.where(terminal, 0.0, v)   # the terminal state is worth 0 (COC is free there)
        backup[:, a] = R[:, a] + model.discount * (v * model.sigma_weights).sum(axis=1)
    tol = small_cfg.mdp.solver.tolerance
    assert np.max(np.abs(backup - table.q[pick])) < tol
    assert table.meta["residual"] < tol


def test_mirror_symmetry(small_table):
    # theta -> -theta, psi -> -psi maps grid nodes onto grid nodes and swaps left and right
    grid = small_table.grid
    q = small_table.q.reshape(grid.shape + (6,))
    nt, npsi = grid.shape[1], grid.shape[2]
    mirror_t = (-np.arange(nt)) % nt
    mirror_p = (-np.arange(npsi)) % npsi
    qm = q[:, mirror_t][:, :, mirror_p]
    assert np.allclose(q[..., SR], qm[..., SL], atol=1e-10)
    assert np.allclose(q[..., WR], qm[..., WL], atol=1e-10)
    assert np.allclose(q[..., MAINTAIN], qm[..., MAINTAIN], atol=1e-10)
    assert np.allclose(q[..., COC], qm[..., COC], atol=1e-10)


def test_mirror_symmetry_off_grid(small_table):
    rng = np.random.default_rng(2)
    s = np.column_stack([rng.uniform(0, 1800, 300), rng.uniform(0, 7, 300),
                         rng.uniform(0, 7, 300), np.full(300, 50.0), np.full(300, 50.0)])
    m = s.copy()
    m[:, 1] = wrap_2pi(-s[:, 1])
    m[:, 2] = wrap_2pi(-s[:, 2])
    q, qm = small_table.q_values(s), small_table.q_values(m)
    assert np.allclose(q[:, [SR, WR, MAINTAIN, WL, SL, COC]],
                       qm[:, [SL, WL, MAINTAIN, WR, SR, COC]], atol=1e-10)


def test_head_on_alerts_and_receding_is_clear(small_table):
    head_on = np.array([[400.0, 0.0, np.pi, 50.0, 50.0]])
    receding = np.array([[1500.0, np.pi, np.pi, 50.0, 50.0]])  # behind, flying away
    assert small_table.advisories(head_on)[0] != COC
    assert ACTION_NAMES[small_table.advisories(receding)[0]] == "COC"


def test_beyond_range_returns_terminal_values(small_table):
    far = np.array([[5000.0, 1.0, 2.0, 50.0, 50.0]])
    assert np.allclose(small_table.q_values(far)[0], small_table.model.terminal_reward())
    assert small_table.advisories(far)[0] == COC


def test_values_bounded(small_table):
    # one-step rewards lie in [-1, 0], so values lie in [-1 / (1 - gamma), 0]
    gamma = small_table.model.discount
    assert small_table.q.max() <= 0
    assert small_table.q.min() >= -1 / (1 - gamma) - 1e-9


def test_constant_speed_fast_path_matches_general_lookup(small_cfg):
    # a table over a 3 x 3 speed grid with arbitrary values: a batch whose speeds all sit on
    # one node pair takes the sub-table path; the same states with one odd speed appended take
    # the general path; both must agree with the grid's own interpolation
    from dac.core.config import compose
    from dac.table.grid import Grid
    from dac.table.mdp import PairwiseModel
    from dac.table.vi import QTable

    cfg = compose(["mdp.grid.rho.n=9", "mdp.grid.theta.n=7", "mdp.grid.psi.n=5"])
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    rng = np.random.default_rng(3)
    table = QTable(grid, model, -rng.random((grid.n_states, 6)))
    m = 200
    s = np.column_stack([rng.uniform(0, 1800, m), rng.uniform(-7, 7, m), rng.uniform(0, 7, m),
                         np.full(m, 60.0), np.full(m, 40.0)])
    fast = table.q_values(s)
    mixed = table.q_values(np.vstack([s, [[100.0, 0.0, 0.0, 45.0, 55.0]]]))[:m]
    reference = grid.interpolate(table.q, s)
    assert np.allclose(fast, reference, atol=1e-12)
    assert np.allclose(mixed, reference, atol=1e-12)
