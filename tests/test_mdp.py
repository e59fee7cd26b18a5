"""The pairwise transition and reward against geometry worked out by hand."""

import numpy as np
import pytest

from dac.core.config import compose
from dac.table.grid import Grid
from dac.table.mdp import ACTION_NAMES, COC, PairwiseModel
from dac.table.vi import build_transition


@pytest.fixture(scope="module")
def model():
    cfg = compose()
    return PairwiseModel.from_config(cfg.mdp, 1800.0)


def test_action_order():
    assert ACTION_NAMES == ("SR", "WR", "MAINTAIN", "WL", "SL", "COC")
    assert COC == 5


def test_head_on_maintain_nominal(model):
    # intruder dead ahead at 1000 m flying head-on, both 50 m/s: closes 100 m in one second
    s = np.array([[1000.0, 0.0, np.pi, 50.0, 50.0]])
    nxt, terminal = model.next_states(s, ACTION_NAMES.index("MAINTAIN"))
    assert nxt.shape == (1, 11, 5)
    assert np.allclose(nxt[0, 0], [900.0, 0.0, np.pi, 50.0, 50.0])
    assert not terminal.any()


def test_head_on_strong_left_nominal(model):
    # ownship turns 10 deg left then flies 50 m: it sits at 50 (cos 10, sin 10) = (49.2404,
    # 8.6824); the intruder moves to (950, 0). Range sqrt(900.7596^2 + 8.6824^2) = 900.8015,
    # bearing atan2(-8.6824, 900.7596) - 10 deg = -10.5523 deg = 349.4477 deg, psi = 170 deg.
    s = np.array([[1000.0, 0.0, np.pi, 50.0, 50.0]])
    nxt, _ = model.next_states(s, ACTION_NAMES.index("SL"))
    rho, theta, psi, v_own, v_int = nxt[0, 0]
    assert rho == pytest.approx(900.8015, abs=1e-3)
    assert np.rad2deg(theta) == pytest.approx(349.4477, abs=1e-3)
    assert np.rad2deg(psi) == pytest.approx(170.0, abs=1e-9)
    assert (v_own, v_int) == (50.0, 50.0)


def test_sigma_points(model):
    s = np.array([[1000.0, 0.0, np.pi, 50.0, 50.0]])
    nxt, _ = model.next_states(s, ACTION_NAMES.index("MAINTAIN"))
    assert model.sigma_weights.sum() == pytest.approx(1.0)
    assert model.sigma_weights[0] == 0.5
    # the speed sigma points carry the perturbed speeds into the next state
    speeds = {tuple(x) for x in nxt[0, :, 3:]}
    assert {(45.0, 50.0), (55.0, 50.0), (50.0, 45.0), (50.0, 55.0)} <= speeds
    # under COC the nominal point does not turn; perturbed turn points turn at +/-3 deg/s
    nxt_coc, _ = model.next_states(s, COC)
    assert np.allclose(nxt_coc[0, 0], [900.0, 0.0, np.pi, 50.0, 50.0])
    assert np.rad2deg(nxt_coc[0, 1, 2]) == pytest.approx(177.0)
    assert np.rad2deg(nxt_coc[0, 2, 2]) == pytest.approx(183.0)


def test_leaving_the_grid_is_terminal(model):
    s = np.array([[1790.0, np.pi, np.pi, 50.0, 50.0]])  # behind, flying away: opens 100 m/s
    _, terminal = model.next_states(s, COC)
    assert terminal.all()


def test_reward_range_and_terms(model):
    rho = np.array([0.0, 100.0, 150.0, 1000.0, 1800.0])
    s = np.stack([rho, 0 * rho, 0 * rho, 50 + 0 * rho, 50 + 0 * rho], axis=1)
    r = model.reward(s)
    assert r.shape == (5, 6)
    assert np.all(r <= 0) and np.all(r >= -1)
    # worst case: strong turn inside NMAC at rho = 0 is exactly -1
    assert r[0, 0] == pytest.approx(-1.0)
    norm = 50 + 100 * 3 + 7000 + np.e * 500
    assert r[3, COC] == pytest.approx(-500 * np.exp(-(1000 - 150) / 150) / norm)
    assert r[3, 1] - r[3, COC] == pytest.approx(-(50 + 3 * 25) / norm)
    assert np.allclose(model.terminal_reward(), [-(50 + 300) / norm, -(50 + 75) / norm,
                                                 -50 / norm, -(50 + 75) / norm,
                                                 -(50 + 300) / norm, 0.0])


def test_transition_rows_are_distributions():
    cfg = compose(["mdp=small"])
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    T = build_transition(grid, model, chunk_states=1000, progress=False)
    n = grid.n_states
    assert T.shape == (6 * n, n)
    assert T.data.min() > 0
    sums = np.asarray(T.sum(axis=1)).ravel()
    # the mass that stays on the grid plus the mass that goes terminal is 1 for every row
    states = grid.states()
    for a in range(6):
        _, terminal = model.next_states(states, a)
        off = (terminal * model.sigma_weights).sum(axis=1)
        assert np.allclose(sums[a * n:(a + 1) * n] + off, 1.0, atol=1e-12)
    # close-in states never leave: their rows sum to exactly 1
    near = states[:, 0] < 1000
    assert np.allclose(sums[:n][near], 1.0)


def test_nmac_step_at_the_radius(model):
    """Closeness at 149 m and 151 m, worked out by hand: the 7000 NMAC term is paid inside
    150 m only; the exponential term is continuous across it."""
    s = np.array([[149.0, 0.0, 0.0, 50.0, 50.0], [151.0, 0.0, 0.0, 50.0, 50.0]])
    r = model.reward(s)
    norm = 50 + 100 * 3 + 7000 + np.e * 500
    assert r[0, COC] == pytest.approx(-(7000 + 500 * np.exp(1 / 150)) / norm, rel=1e-12)
    assert r[1, COC] == pytest.approx(-500 * np.exp(-1 / 150) / norm, rel=1e-12)
    # an advisory adds only its manoeuvre terms (SR: 50 + 3 * 10^2) on both sides
    assert r[0, 0] - r[0, COC] == pytest.approx(-(50 + 300) / norm, rel=1e-12)
    assert r[1, 0] - r[1, COC] == pytest.approx(-(50 + 300) / norm, rel=1e-12)
