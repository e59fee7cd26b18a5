"""Guards of dac.cas.encoding found unguarded by the mutation sample: the sensing range's closed
bound, sectors of float32 input computed in float64, and the encoding error's key."""

import numpy as np
import pytest

from dac.cas.encoding import Encoder, select_slots
from dac.core.config import ConfigError, compose


@pytest.mark.parametrize("scheme", ["sector", "closest"])
def test_intruder_exactly_at_the_sensing_range_is_encoded(scheme):
    """Only intruders *farther* than the sensing range are left out: one at exactly the
    range fills a slot, one a millimetre beyond does not."""
    states = np.array([[1000.0, 0.3, 1.0, 50.0, 50.0], [1000.001, 0.3, 1.0, 50.0, 50.0]])
    slots, present = select_slots(states, np.array([0, 1]), 2, scheme, 1000.0)
    assert present[0].sum() == 1 and not present[1].any()
    np.testing.assert_array_equal(slots[0][present[0]][0], states[0])


def test_float32_bearing_just_past_270_deg_is_in_the_front_right_sector():
    """float32(3 pi / 2) is a bearing just above 270 deg, so sector 3 (front-right) by the
    [k * 90, (k + 1) * 90) deg rule; the sector is computed on the float64 value (in float32
    arithmetic the floor division gives sector 2)."""
    theta = np.float32(3 * np.pi / 2)
    assert float(theta) >= 3 * np.pi / 2          # the rule's answer: sector 3
    states = np.array([[500.0, theta, 0.0, 50.0, 50.0]], dtype=np.float32)
    slots, present = select_slots(states, np.array([0]), 1, "sector", 1000.0)
    np.testing.assert_array_equal(present[0], [False, False, False, True])
    assert slots[0, 3, 1] == float(theta)


def test_unknown_encoding_in_the_config_names_the_key():
    """`Encoder.from_config` rejects an unknown scheme with a ConfigError naming the dotted
    key `correction.encoding` and the choices."""
    corr = compose(["correction=sector"]).correction
    corr.encoding = "quadrant"
    with pytest.raises(ConfigError, match=r"^correction\.encoding='quadrant': must be one of "
                                          r"sector, closest, attention$"):
        Encoder.from_config(corr)
