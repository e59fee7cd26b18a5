"""Slot encodings of the deep-correction input on hand-placed intruders (SPEC section 3)."""

import numpy as np
import pytest

from dac.cas.encoding import OBS_DIM, Encoder, destination_features, fuse_max_min, select_slots
from dac.core.geometry import relative_state


def place(own_heading, intruders, own_xy=(0.0, 0.0), v=50.0):
    """Pairwise states of one ownship against intruders given as (x, y, heading)."""
    xy = np.array([(x, y) for x, y, _ in intruders], dtype=float)
    h = np.array([hd for _, _, hd in intruders], dtype=float)
    n = len(intruders)
    return relative_state(np.tile(own_xy, (n, 1)), np.full(n, own_heading), np.full(n, v),
                          xy, h, np.full(n, v))


ENC = dict(sensing_range=1000.0)


def test_sector_quadrants_relative_to_heading():
    # ownship heading north: "front-left" (theta in [0, 90)) is north-west
    states = place(np.pi / 2, [(-300, 300, 0.0),    # front-left  -> slot 0
                               (-300, -300, 0.0),   # rear-left   -> slot 1
                               (300, -300, 0.0),    # rear-right  -> slot 2
                               (300, 300, 0.0)])    # front-right -> slot 3
    slots, present = select_slots(states, np.zeros(4, int), 1, "sector", **ENC)
    assert present.all()
    np.testing.assert_allclose(slots[0], states)
    assert np.all((slots[0, :, 1] >= np.arange(4) * np.pi / 2)
                  & (slots[0, :, 1] < (np.arange(4) + 1) * np.pi / 2))


def test_sector_keeps_closest_in_each_quadrant_and_zeros_empty():
    states = place(0.0, [(800, 100, 0.0), (200, 50, 1.0), (500, 300, 2.0),  # all front-left
                         (-100, -400, 0.0)])                                # rear-right
    slots, present = select_slots(states, np.zeros(4, int), 1, "sector", **ENC)
    assert present[0].tolist() == [True, False, True, False]
    np.testing.assert_allclose(slots[0, 0], states[1])        # the nearest of the three
    np.testing.assert_allclose(slots[0, 2], states[3])
    assert np.all(slots[0, [1, 3]] == 0.0)


def test_closest_orders_by_range_and_keeps_four():
    states = place(0.3, [(600, 0, 0.0), (0, 200, 0.0), (-900, 0, 0.0), (0, -400, 0.0),
                         (300, 300, 0.0), (10, 950, 0.0)])
    slots, present = select_slots(states, np.zeros(6, int), 1, "closest", **ENC)
    assert present.all()
    rho = np.hypot(*np.array([(600, 0), (0, 200), (-900, 0), (0, -400), (300, 300),
                              (10, 950)]).T)
    np.testing.assert_allclose(slots[0, :, 0], np.sort(rho)[:4])


def test_sensing_range_and_empty_ownship():
    states = place(0.0, [(1500, 0, 0.0), (0, 400, 0.0)])
    owner = np.array([0, 0])
    for scheme in ("sector", "closest"):
        slots, present = select_slots(states, owner, 2, scheme, **ENC)
        assert present[0].sum() == 1 and not present[1].any()     # ownship 1 senses nothing
        assert np.all(slots[1] == 0.0)


def test_vectorised_matches_per_ownship_loop():
    rng = np.random.default_rng(3)
    m, n_own = 400, 37
    states = np.column_stack([rng.uniform(0, 1200, m), rng.uniform(0, 2 * np.pi, m),
                              rng.uniform(0, 2 * np.pi, m), np.full(m, 50.0),
                              rng.uniform(40, 60, m)])
    owner = rng.integers(0, n_own, m)
    for scheme in ("sector", "closest"):
        slots, present = select_slots(states, owner, n_own, scheme, **ENC)
        for i in range(n_own):
            s = states[(owner == i) & (states[:, 0] <= 1000.0)]
            ref_s, ref_p = select_slots(s, np.zeros(len(s), int), 1, scheme, **ENC)
            np.testing.assert_array_equal(present[i], ref_p[0])
            np.testing.assert_allclose(slots[i], ref_s[0])


def test_encode_scaling_and_destination_features():
    enc = Encoder("closest", 1000.0)
    states = place(0.0, [(0, 500, np.pi)])
    dest = destination_features([[0.0, 0.0]], [np.pi / 2], [[5000.0, 0.0]], [5100.0])
    # heading north, destination east: heading - bearing = +pi/2 (destination to the right)
    np.testing.assert_allclose(dest, [[np.pi / 2, 5000.0, 5100.0]])
    obs, slots, present = enc.encode(states, np.zeros(1, int), 1, dest)
    assert obs.shape == (1, OBS_DIM) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[0, :5], [0.5, 0.25, 0.5, 1.0, 1.0], rtol=1e-6)
    assert np.all(obs[0, 5:20] == 0.0)
    np.testing.assert_allclose(obs[0, 20:], [0.5, 0.5, 0.51], rtol=1e-6)


def test_max_min_fusion_over_present_slots():
    q = np.arange(24, dtype=float).reshape(1, 4, 6)
    present = np.array([[False, True, True, False]])
    np.testing.assert_array_equal(fuse_max_min(q, present, np.full(6, -9.0))[0], q[0, 1])
    empty = fuse_max_min(q, np.zeros((1, 4), bool), np.full(6, -9.0))
    np.testing.assert_array_equal(empty[0], np.full(6, -9.0))


def test_unknown_encoding_names_the_key():
    from dac.core.config import ConfigError

    with pytest.raises(ConfigError, match="correction.encoding"):
        select_slots(np.zeros((1, 5)), np.zeros(1, int), 1, "quadrant", 1000.0)
