"""Guards of dac.table.mdp found unguarded by the mutation sample: the config errors' keys and the
required count, and the closeness penalty's float64 arithmetic on float32 input."""

import math

import numpy as np
import pytest

from dac.core.config import ConfigError, compose
from dac.table.mdp import PairwiseModel


@pytest.fixture
def mdp_cfg():
    return compose(["mdp=small"]).mdp


def test_wrong_number_of_turn_rates_names_the_key_and_the_count(mdp_cfg):
    """Four advisory rates for five advisories: the error names `mdp.turn_rates_deg_s` with the
    values as given (degrees per second) and says five are needed (SR, WR, MAINTAIN, WL, SL)."""
    mdp_cfg.turn_rates_deg_s = [-3.0, -1.5, 0.0, 1.5]
    with pytest.raises(ConfigError, match=r"^mdp\.turn_rates_deg_s=\[-3\.0, -1\.5, 0\.0, 1\.5\]: "
                                          r"needs 5 rates "
                                          r"\(SR, WR, MAINTAIN, WL, SL\)$"):
        PairwiseModel.from_config(mdp_cfg, 1800.0)


def test_sigma_weights_not_summing_to_one_name_the_key(mdp_cfg):
    """w_nominal + 10 w_other != 1 (each weight in range on its own) is a ConfigError that
    names the dotted key `mdp.noise.w_other` and its value."""
    mdp_cfg.noise.w_nominal = 0.5
    mdp_cfg.noise.w_other = 0.06        # 0.5 + 0.6 = 1.1
    with pytest.raises(ConfigError, match=r"^mdp\.noise\.w_other=0\.06: "):
        PairwiseModel.from_config(mdp_cfg, 1800.0)


def test_closeness_of_float32_ranges_is_the_float64_formula(mdp_cfg):
    """Closeness at float32 ranges is w_nmac 1{rho < rho_nmac} + w_rho exp(-(rho - rho_nmac)
    / rho_nmac) evaluated in float64 on the (exactly widened) values, by `math.exp`."""
    m = PairwiseModel.from_config(mdp_cfg, 1800.0)
    rho = np.array([0.0, 120.7, 150.0, 333.3, 1234.5, 1799.9], dtype=np.float32)
    want = [m.w_nmac * (float(r) < m.rho_nmac)
            + m.w_rho * math.exp(-(float(r) - m.rho_nmac) / m.rho_nmac) for r in rho]
    got = m.closeness(rho)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)


def world_frame_successor(s, turn_rate, dt):
    """The nominal successor worked in the world frame: ownship at the origin heading 0
    turns to h = turn_rate dt and flies v_own dt along h; the intruder, at rho (cos theta,
    sin theta) with heading psi, flies v_int dt straight; the new state is the intruder's
    offset seen from the new ownship (rotated by -h), its heading psi - h."""
    rho, theta, psi, v_own, v_int = s
    h = turn_rate * dt
    own = v_own * dt * np.array([math.cos(h), math.sin(h)])
    intr = rho * np.array([math.cos(theta), math.sin(theta)]) \
        + v_int * dt * np.array([math.cos(psi), math.sin(psi)])
    rot = np.array([[math.cos(h), math.sin(h)], [-math.sin(h), math.cos(h)]])
    x, y = rot @ (intr - own)
    return [math.hypot(x, y), math.atan2(y, x) % (2 * math.pi), (psi - h) % (2 * math.pi),
            v_own, v_int]


@pytest.mark.parametrize("dt", [2.0, 0.5])
def test_nominal_successor_scales_with_the_time_step(mdp_cfg, dt):
    """With `mdp.dt` other than 1 s the ownship turns turn_rate * dt and both aircraft fly
    v * dt: head-on at 1000 m, 50 m/s each, MAINTAIN closes 200 m in 2 s (50 m in 0.5 s);
    every advisory's nominal successor matches the world-frame reference."""
    from dac.table.mdp import ACTION_NAMES

    mdp_cfg.dt = dt
    m = PairwiseModel.from_config(mdp_cfg, 1800.0)
    head_on = np.array([[1000.0, 0.0, np.pi, 50.0, 50.0]])
    nxt, _ = m.next_states(head_on, ACTION_NAMES.index("MAINTAIN"))
    np.testing.assert_allclose(nxt[0, 0], [1000.0 - 100.0 * dt, 0.0, np.pi, 50.0, 50.0],
                               rtol=0, atol=1e-9)
    states = np.array([[1000.0, 0.0, np.pi, 50.0, 50.0], [600.0, 0.7, 4.0, 45.0, 55.0],
                       [1500.0, 5.5, 1.2, 60.0, 40.0]])
    for a, rate_deg in enumerate(mdp_cfg.turn_rates_deg_s):
        nxt, _ = m.next_states(states, a)
        want = [world_frame_successor(s, math.radians(rate_deg), dt) for s in states]
        np.testing.assert_allclose(nxt[:, 0], want, rtol=0, atol=1e-9,
                                   err_msg=ACTION_NAMES[a])
