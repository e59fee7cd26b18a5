"""Guards of dac.mdp found unguarded by the mutation sample: the config errors' keys and the
required count, and the closeness penalty's float64 arithmetic on float32 input."""

import math

import numpy as np
import pytest

from dac.config import ConfigError, compose
from dac.mdp import PairwiseModel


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
