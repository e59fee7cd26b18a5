"""Multilinear interpolation on the rectangular grid with periodic angle axes."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dac.core.config import compose
from dac.table.grid import Axis, Grid

TWO_PI = 2 * np.pi


def make_grid():
    return Grid([
        Axis("rho", 0.0, 1800.0, 7),
        Axis("theta", 0.0, TWO_PI, 8, periodic=True),
        Axis("psi", 0.0, TWO_PI, 5, periodic=True),
        Axis("v_own", 40.0, 60.0, 3),
        Axis("v_int", 40.0, 60.0, 2),
    ])


def test_exact_at_nodes_single_vertex():
    grid = make_grid()
    rng = np.random.default_rng(0)
    values = rng.normal(size=grid.n_states)
    states = grid.states()
    idx, w = grid.interpolants(states)
    # every node is reached with one vertex of weight exactly 1: itself
    assert np.all(np.sort(w, axis=1)[:, -1] == 1.0)
    assert np.array_equal(idx[np.arange(len(idx)), np.argmax(w, axis=1)], np.arange(grid.n_states))
    assert np.allclose(grid.interpolate(values, states), values, atol=1e-12)


def test_linear_along_rho_edge():
    grid = make_grid()
    values = grid.states()[:, 0] * 2.0 + 7.0  # linear in rho
    pts = np.array([[100.0, 0.0, 0.0, 40.0, 40.0], [1234.5, 0.0, 0.0, 40.0, 40.0]])
    assert np.allclose(grid.interpolate(values, pts), pts[:, 0] * 2.0 + 7.0)


def test_multilinear_function_reproduced_off_nodes():
    # a function linear in each bounded coordinate is interpolated exactly inside the box
    grid = make_grid()
    s = grid.states()
    f = lambda x: 1.0 + 0.3 * x[:, 0] - 2.0 * x[:, 3] + 0.01 * x[:, 0] * x[:, 4]
    pts = np.array([[333.0, 0.0, 0.0, 47.0, 52.0], [1799.0, 0.0, 0.0, 59.9, 40.1]])
    assert np.allclose(grid.interpolate(f(s), pts), f(pts))


def test_periodic_wrap_across_two_pi():
    grid = make_grid()
    h = TWO_PI / 8
    theta_nodes = grid.states()[:, 1]
    values = np.where(np.isclose(theta_nodes, 0.0), 1.0, 0.0)  # 1 on the theta = 0 node only
    base = [600.0, 0.0, 0.0, 50.0, 40.0]
    p = np.array([base, base, base])
    p[0, 1] = TWO_PI - h / 4     # a quarter cell below 2pi: 3/4 of the way to node 0
    p[1, 1] = -h / 4            # the same angle, negative
    p[2, 1] = TWO_PI - h / 4 + 4 * TWO_PI
    out = grid.interpolate(values, p)
    assert np.allclose(out, 0.75)


def test_bounded_axes_clamp():
    grid = make_grid()
    values = grid.states()[:, 0]
    p = np.array([[2500.0, 0.0, 0.0, 70.0, 30.0], [-5.0, 1.0, 1.0, 50.0, 50.0]])
    assert np.allclose(grid.interpolate(values, p), [1800.0, 0.0])


finite = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(finite, finite, finite, finite, finite), min_size=1, max_size=20))
def test_weights_nonnegative_sum_to_one(points):
    grid = make_grid()
    idx, w = grid.interpolants(np.array(points))
    assert np.all(w >= 0)
    assert np.allclose(w.sum(axis=1), 1.0)
    assert np.all((idx >= 0) & (idx < grid.n_states))


@settings(max_examples=100, deadline=None)
@given(st.floats(0, 1800), st.floats(-20, 20), st.floats(-20, 20))
def test_interpolant_recovers_coordinates(rho, theta, psi):
    # interpolating the node coordinates gives back the point (for periodic axes, through
    # cos/sin of the node angle only at nodes; here check rho which is bounded and linear)
    grid = make_grid()
    p = np.array([[rho, theta, psi, 45.0, 55.0]])
    # nodes snap within 1e-9 of a spacing, so the coordinate comes back to within a micrometre
    assert np.allclose(grid.interpolate(grid.states()[:, 0], p), rho, atol=1e-6)
    assert np.allclose(grid.interpolate(grid.states()[:, 3], p), 45.0)


def test_default_grid_sizes():
    grid = Grid.from_config(compose().mdp.grid)
    assert grid.shape == (65, 24, 24, 3, 3)   # the authors' mid3 (VICAS mid3_disc.jl)
    assert grid.n_states == 336_960
