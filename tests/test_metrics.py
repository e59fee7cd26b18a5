"""Metrics on hand-built traces (SPEC sections 4 and 5)."""

import numpy as np
import pytest

from dac.sim import metrics


def test_nmac_lasting_three_steps_is_three_pair_steps_and_one_event():
    trace = [[], [(3, 7)], [(7, 3)], [(3, 7)], []]
    assert metrics.count_nmac(trace) == (3, 1)


def test_nmac_events_count_entries_of_each_pair():
    # pair (1, 2) enters twice; pair (1, 5) enters once while (1, 2) is inside
    trace = [[(1, 2)], [(1, 2), (1, 5)], [(1, 5)], [(1, 2)], []]
    assert metrics.count_nmac(trace) == (5, 3)


def test_a_pair_back_after_a_step_with_no_nmac_is_a_new_event():
    # the empty step in between must forget (1, 2): an empty step is skipped only when the
    # step before was empty too
    assert metrics.count_nmac([[(1, 2)], [], [(1, 2)], [], []]) == (2, 2)
    assert metrics.count_nmac([[], [], [(4, 9)], [(4, 9)]]) == (2, 1)


def test_pair_keys_are_order_free_and_distinct():
    k = metrics.pair_keys(np.array([1, 2, 0]), np.array([2, 1, 2]))
    assert k[0] == k[1] and k[0] != k[2]


def test_nmac_rates_by_hand():
    # 12 pair-steps over 4 aircraft flying 1000 s each: 12 / 4000 * 1e3 = 3
    assert metrics.nmac_paper(12, 4000.0) == pytest.approx(3.0)
    # 2 events in 7200 aircraft-seconds = 2 flight hours: 1 per flight hour
    assert metrics.nmac_events_per_fh(2, 7200.0) == pytest.approx(1.0)
    assert np.isnan(metrics.nmac_paper(0, 0.0))


def test_route_length_by_hand():
    # a straight 1000 m flight arriving 150 m short, and a 2000 m flight that flew 2850 m
    flown = np.array([850.0, 2850.0])
    straight = np.array([1000.0, 2000.0])
    assert metrics.route_length_norm(flown, straight, 150.0) == pytest.approx(4000.0 / 3000.0)
    assert np.isnan(metrics.route_length_norm(np.array([]), np.array([]), 150.0))


def test_encounter_bins():
    counts = metrics.encounter_counts(np.array([0, 1, 1, 2, 7, 6, 5, 0, 3, 4, 12]))
    np.testing.assert_array_equal(counts, [2, 1, 1, 1, 1, 3])
    dist = metrics.encounter_distribution(counts)
    assert dist.sum() == pytest.approx(1.0)
    assert dist[0] == pytest.approx(2 / 9)
    assert np.all(np.isnan(metrics.encounter_distribution(np.zeros(6))))


def test_total_variation():
    p = np.array([0.5, 0.2, 0.1, 0.1, 0.05, 0.05])
    assert metrics.total_variation(p, p) == 0.0
    assert metrics.total_variation([1, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1]) == pytest.approx(1.0)
    assert metrics.total_variation([0.5, 0.5], [0.25, 0.75]) == pytest.approx(0.25)


def test_severity_and_standard_errors():
    np.testing.assert_allclose(metrics.severity([0.0, 75.0, 150.0, 200.0], 150.0),
                               [1.0, 0.5, 0.0, 0.0])
    assert metrics.binomial_se(0.5, 100) == pytest.approx(0.05)
    mean, se = metrics.mean_se([1.0, 2.0, 3.0])
    assert mean == pytest.approx(2.0) and se == pytest.approx(1.0 / np.sqrt(3))
