"""dac.analysis.stats on synthetic data with a known effect: the 95 % intervals of a paired
difference cover the true difference in about 95 % of simulated studies, a null difference is
called in about 5 % or less. Also hand-worked cases (the moments, Holm) and the pairing."""

from __future__ import annotations

import numpy as np
import pytest

from dac.analysis import stats

SIMS = 400          # binomial s.e. of a 95 % coverage over 400 studies: 1.1 %


def _study(rng, diff, n_a=5, n_b=1, seeds=10, s_net=0.3, s_traffic=0.5, rho=0.8, s_res=0.2):
    """Runs of A (n_a networks x seeds) and B (n_b x seeds) over the same traffic: traffic
    effects correlated by `rho` between the two CAS, a new draw of networks per study."""
    t = rng.normal(size=(2, seeds))
    t_b = rho * t[0] + np.sqrt(1 - rho ** 2) * t[1]
    a = (diff + s_net * rng.normal(size=(n_a, 1)) + s_traffic * t[0]
         + s_res * rng.normal(size=(n_a, seeds)))
    b_net = s_net * rng.normal(size=(n_b, 1)) if n_b > 1 else 0.0
    b = b_net + s_traffic * t_b + s_res * rng.normal(size=(n_b, seeds))
    return a, (b[0] if n_b == 1 else b)


@pytest.mark.parametrize("n_a,n_b", [(5, 1), (3, 1), (5, 5)])
def test_the_95_percent_interval_covers_the_true_difference_about_95_percent(n_a, n_b):
    rng = np.random.default_rng(7)
    covered = 0
    for _ in range(SIMS):
        a, b = _study(rng, 0.4, n_a, n_b)
        c = stats.paired_difference(a, b)
        covered += c.lo <= 0.4 <= c.hi
    assert 0.92 <= covered / SIMS <= 0.985, covered / SIMS


def test_a_null_difference_is_called_at_most_about_5_percent():
    rng = np.random.default_rng(11)
    calls = sum(stats.paired_difference(*_study(rng, 0.0)).p < 0.05 for _ in range(SIMS))
    assert calls / SIMS <= 0.075, calls / SIMS


def test_ignoring_the_networks_would_undercover():
    """The guard of the random effect: the same studies with networks treated as more seeds
    (every run independent) cover far less than 95 %; ours does not."""
    rng = np.random.default_rng(3)
    naive = ours = 0
    for _ in range(SIMS):
        a, b = _study(rng, 0.4, s_net=0.6)
        c = stats.paired_difference(a, b)
        ours += c.lo <= 0.4 <= c.hi
        d = (a - b[None, :]).ravel()
        half = 1.96 * d.std(ddof=1) / np.sqrt(d.size)
        naive += d.mean() - half <= 0.4 <= d.mean() + half
    assert naive / SIMS < 0.85 and ours / SIMS >= 0.92


def test_pairing_by_seed_removes_the_shared_traffic():
    """With traffic shared exactly (rho 1) and no other noise between the two, the difference
    is known to within the networks and residuals: a far narrower interval than unpaired."""
    rng = np.random.default_rng(5)
    a, b = _study(rng, 0.4, s_traffic=2.0, rho=1.0)
    paired = stats.paired_difference(a, b)
    shuffled = stats.paired_difference(a, b[rng.permutation(b.size)])
    assert paired.se * 3 < shuffled.se


def test_a_hand_worked_case():
    """A: 2 networks x 3 seeds, B: a table. d_seed = (1, 2, 3) - (0, 0, 0)... worked out:
    a = [[1, 2, 3], [3, 4, 5]], b = [0, 1, 2]: per-seed means of A 2, 3, 4, D_s = 2, 2, 2
    (var 0); network means 2 and 4 (grand 3): MS_net = 3 * (1 + 1) / 1 = 6; residuals 0:
    Var = 6 / (2 * 3) = 1, se 1, df = 1 (one network contrast), diff 3 - 1 = 2."""
    c = stats.paired_difference([[1, 2, 3], [3, 4, 5]], [0, 1, 2])
    assert c.diff == pytest.approx(2.0) and c.se == pytest.approx(1.0)
    assert c.df == pytest.approx(1.0)
    assert c.hi - c.diff == pytest.approx(12.706, abs=1e-3)          # t(0.975, 1)


def test_holm_adjusts_a_family_step_down():
    """Worked by hand: sorted p 0.01, 0.03, 0.04 times 3, 2, 1 -> 0.03, 0.06, 0.04, made
    monotone -> 0.03, 0.06, 0.06; only the first is called at 5 %."""
    reject, adjusted = stats.holm([0.01, 0.04, 0.03])
    assert adjusted.tolist() == pytest.approx([0.03, 0.06, 0.06])
    assert reject.tolist() == [True, False, False]


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="same seeds"):
        stats.paired_difference(np.zeros((2, 3)), np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        stats.paired_difference([[1.0, np.nan]], [0.0, 0.0])


def test_the_df_never_collapses_below_its_least_informed_term():
    """Two networks that disagree wildly, seed by seed, against a table: the subtracted
    residual nearly cancels the rest and Satterthwaite's df falls to 0.005 (an interval of
    +-3e152); floored at the network term's df (1), the interval is t(0.975, 1) x s.e."""
    c = stats.paired_difference([[0.0, 7.0, 7.0], [8.0, 1.0, 0.0]], [8.0, 0.0, 5.0])
    assert c.df == pytest.approx(1.0) and c.diff == pytest.approx(-0.5)
    assert c.hi - c.diff == pytest.approx(12.706 * c.se, rel=1e-3)
