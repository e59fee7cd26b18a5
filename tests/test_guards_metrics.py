"""Edge cases of the metrics (killing the mutmut survivors of dac/metrics.py; docs/testing.md):
each boundary of a guard, and the exact NaN of an undefined rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dac import metrics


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
