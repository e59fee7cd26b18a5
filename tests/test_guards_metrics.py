"""Edge cases of the metrics (killing the mutmut survivors of dac/sim/metrics.py;
docs/reference/testing.md): each boundary of a guard, and the exact NaN of an undefined rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dac.sim import metrics


@pytest.mark.parametrize("fn", [metrics.nmac_paper, metrics.nmac_events_per_fh])
def test_rates_are_nan_without_flight_and_defined_for_any_positive_time(fn):
    assert math.isnan(fn(3, 0.0)) and math.isnan(fn(3, -1.0))
    assert fn(3, 0.5) == pytest.approx(6000.0 if fn is metrics.nmac_paper else 21600.0)
    assert fn(2, 1.0) == pytest.approx(2000.0 if fn is metrics.nmac_paper else 7200.0)


def test_count_nmac_accepts_pairs_of_any_shape_and_float_ids():
    # one pair inside for 2 steps (one event), then two new ones
    steps = [[(0.0, 1.0)], [[1, 0]], np.array([[0, 1], [2, 3], [4, 5]]).ravel()]
    assert metrics.count_nmac(steps) == (1 + 1 + 3, 1 + 2)


def test_route_length_norm_edges():
    assert math.isnan(metrics.route_length_norm([], [1000.0], 120.0))
    assert math.isnan(metrics.route_length_norm([900.0], [0.0], 120.0))
    assert metrics.route_length_norm([880, 1880], [1000, 2000], 120) == pytest.approx(1.0)
    # integer inputs: no integer division anywhere
    assert metrics.route_length_norm([1], [3], 0) == pytest.approx(1 / 3)


def test_encounter_distribution_edges():
    assert np.isnan(metrics.encounter_distribution(np.zeros(6))).all()
    np.testing.assert_array_equal(metrics.encounter_distribution([0, 1, 0, 0, 0, 0]),
                                  [0, 1, 0, 0, 0, 0])
    np.testing.assert_allclose(metrics.encounter_distribution([1, 3, 0, 0, 0, 0]),
                               [0.25, 0.75, 0, 0, 0, 0])


def test_binomial_se_edges():
    assert math.isnan(metrics.binomial_se(0.5, 0))
    assert metrics.binomial_se(0.5, 1) == pytest.approx(0.5)
    assert metrics.binomial_se(0.2, 4) == pytest.approx(0.2)


def test_mean_se_edges():
    m, se = metrics.mean_se([])
    assert math.isnan(m) and math.isnan(se)
    m, se = metrics.mean_se([4.0])
    assert m == 4.0 and math.isnan(se)
    m, se = metrics.mean_se([1, 3])              # ints: mean 2, sd sqrt(2), se 1
    assert (m, se) == (pytest.approx(2.0), pytest.approx(1.0))
    m, se = metrics.mean_se([1.0, np.nan, 3.0, np.inf])
    assert (m, se) == (pytest.approx(2.0), pytest.approx(1.0))


# -- survivors of the sampled mutmut run (docs/reference/testing.md) -------------------------------

def test_pair_keys_accept_float_ids_on_either_side_and_are_order_free():
    """Ids given as floats (as read back from a table) key the same pairs as integer ids:
    (3, 7) -> 3 * 2**31 + 7, whichever side holds which id."""
    want = [3 * 2**31 + 7, 2 * 2**31 + 9]
    ints_a, floats_b = np.array([7, 2]), np.array([3.0, 9.0])
    assert metrics.pair_keys(ints_a, floats_b).tolist() == want
    assert metrics.pair_keys(floats_b, ints_a).tolist() == want
    assert metrics.pair_keys(floats_b, ints_a).dtype == np.int64


def test_nmac_counter_starts_with_no_pair_inside():
    """The first step a pair is inside is an event, whatever memory the counter's start
    state could reuse: a just-freed buffer holding that very key is handed to the next small
    array numpy allocates."""
    for i, j in [(0, 1), (3, 7), (12, 5)]:
        key = metrics.pair_keys([i], [j])
        stale = np.array(key, dtype=np.int64)
        del stale
        counter = metrics.NmacEventCounter()
        assert counter.update(key) == 1
        assert (counter.events, counter.pair_steps) == (1, 1)


def test_encounter_distribution_is_float64_whatever_the_count_dtype():
    """float32 counts (1, 2): the shares are exactly 1/3 and 2/3 in float64, not float32's
    nearest values."""
    got = metrics.encounter_distribution(np.array([1, 2, 0, 0, 0, 0], dtype=np.float32))
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, [1 / 3, 2 / 3, 0, 0, 0, 0])


def test_mean_se_in_float64_and_missing_values_dropped():
    """float32 values (2**24, 1, 1, 1): the mean is 4194304.75 (float32 arithmetic rounds
    each 2**24 + 1 back to 2**24, giving 4194304); None counts as missing; the s.e. matches
    `statistics.stdev` / sqrt(n)."""
    import statistics

    x = [2.0**24, 1.0, 1.0, 1.0]
    m, se = metrics.mean_se(np.array(x, dtype=np.float32))
    assert m == 4194304.75
    assert se == pytest.approx(statistics.stdev(x) / 2.0, rel=1e-12)
    assert metrics.mean_se([1.0, None, 3.0]) == (pytest.approx(2.0), pytest.approx(1.0))


def test_mean_se_of_one_value_warns_nothing():
    """One value: NaN s.e. without numpy's 'Degrees of freedom <= 0' RuntimeWarning (a
    one-seed group must not warn, nor fail under -W error)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m, se = metrics.mean_se([4.0])
    assert m == 4.0 and math.isnan(se)


# -- survivors of the second sampled mutmut run (seed 1; docs/reference/testing.md) ----------------

def test_nmac_counter_compares_float_keys_exactly_as_int64():
    """Keys given as floats (as read back from a table) are the int64 keys: the pairs
    (2**29, 2**30) and (2**29, 2**30 + 1) have keys one apart, which float64 cannot
    tell apart; a float key of one pair must not hide the next step's other pair (one event
    each step, in either order)."""
    k0 = metrics.pair_keys([2**29], [2**30])
    k1 = metrics.pair_keys([2**30 + 1], [2**29])
    assert k0.tolist() == [2**60 + 2**30] and k1.tolist() == [2**60 + 2**30 + 1]
    assert float(k0[0]) == float(k1[0])            # one apart: the same float64
    for first, second in [(k0.astype(float), k1), (k1, k0.astype(float))]:
        counter = metrics.NmacEventCounter()
        assert counter.update(first) == 1
        assert counter.update(second) == 1
        assert (counter.events, counter.pair_steps) == (2, 2)
