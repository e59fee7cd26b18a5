"""Paired comparisons of two CAS with trained networks as a random effect (the verdict's
statistics).

Every CAS at a rate flies the same traffic seeds, so runs pair by seed. A corrected CAS flies
each seed once per trained network (networks x seeds, crossed). The quantity compared is the
CAS's mean over the population of networks and traffic; its estimate is the grand mean of its
runs. For a run of CAS A with network n on seed s the model is

    y_A(n, s) = mu_A + a_n + t_A(s) + e,      a_n ~ (0, s_a^2), e ~ (0, s_e^2),

with the traffic effect t_A(s) shared, up to correlation, with every other CAS flying seed s,
and a table CAS being the case of one network with s_a = 0. The difference of grand means of A
and B has variance

    s_a^2 / N_A + s_b^2 / N_B + Var(t_A - t_B) / S + s_eA^2 / (N_A S) + s_eB^2 / (N_B S),

estimated by the method of moments from each CAS's two-way ANOVA (networks x seeds) and the
variance of the per-seed differences D_s = ybar_A(s) - ybar_B(s):

    Var = MS_net(A) / (N_A S) + MS_net(B) / (N_B S) + var(D_s) / S
          - MS_res(A) / (N_A S) - MS_res(B) / (N_B S),

with Satterthwaite's degrees of freedom for a t interval (`scipy.stats.t`). The calls over a
family of comparisons are adjusted with Holm's method (`statsmodels`'s `multipletests`).
tests/test_stats.py checks the intervals' coverage and the null calls' rate on synthetic data
with a known effect.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats as sps


@dataclass(frozen=True)
class Comparison:
    """A - B: the difference of grand means, its s.e., Satterthwaite df, the t interval at
    `level`, and the two-sided p value; `networks` and `seeds` as used."""
    diff: float
    se: float
    df: float
    lo: float
    hi: float
    p: float
    level: float
    networks: tuple[int, int]
    seeds: int


def _grid(y) -> np.ndarray:
    """A CAS's runs as a (networks, seeds) array: 1-d input is one network (a table CAS)."""
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[None, :]
    if y.ndim != 2 or not np.isfinite(y).all():
        raise ValueError(f"runs must be a finite (networks, seeds) array, got shape {y.shape}")
    return y


def _mean_squares(y: np.ndarray) -> tuple[float, float]:
    """(MS_networks, MS_residual) of a two-way layout without replication; (0, 0) for one
    network (no network effect is estimable, and none is assumed)."""
    n, s = y.shape
    if n == 1:
        return 0.0, 0.0
    grand = y.mean()
    net = y.mean(axis=1, keepdims=True)
    seed = y.mean(axis=0, keepdims=True)
    ms_net = s * float(((net - grand) ** 2).sum()) / (n - 1)
    ms_res = float(((y - net - seed + grand) ** 2).sum()) / ((n - 1) * (s - 1))
    return ms_net, ms_res


def paired_difference(a, b, level: float = 0.95) -> Comparison:
    """A - B for runs `a` and `b` (each (networks, seeds), or (seeds,) for a CAS without
    networks), paired by the seed column: column j of both is the same traffic seed."""
    a, b = _grid(a), _grid(b)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"the two CAS must fly the same seeds: {a.shape[1]} against "
                         f"{b.shape[1]} seed columns")
    s = a.shape[1]
    if s < 2:
        raise ValueError("at least 2 paired seeds are needed")
    na, nb = a.shape[0], b.shape[0]
    d_seed = a.mean(axis=0) - b.mean(axis=0)
    ms_d = float(d_seed.var(ddof=1))
    (msn_a, mse_a), (msn_b, mse_b) = _mean_squares(a), _mean_squares(b)
    # (coefficient, mean square, its df) of each term of the variance estimate
    terms = [(1 / s, ms_d, s - 1)]
    for n, msn, mse in ((na, msn_a, mse_a), (nb, msn_b, mse_b)):
        if n > 1:
            terms += [(1 / (n * s), msn, n - 1), (-1 / (n * s), mse, (n - 1) * (s - 1))]
    var = sum(c * m for c, m, _ in terms)
    # a negative moment estimate (sampling noise) falls back to the positive terms alone
    if var <= 0:
        terms = [t for t in terms if t[0] > 0]
        var = sum(c * m for c, m, _ in terms)
    denom = sum((c * m) ** 2 / df for c, m, df in terms if df > 0)
    df = var ** 2 / denom if denom > 0 else float(s - 1)
    # where the subtracted residual nearly cancels the rest, Satterthwaite's df collapses
    # towards 0 (and the t quantile explodes); the estimate holds at least the information of
    # its least informed positive term, so df is floored there
    df = max(df, min(d for c, _, d in terms if c > 0 and d > 0))
    diff = float(a.mean() - b.mean())
    se = float(np.sqrt(max(var, 0.0)))
    q = float(sps.t.ppf(0.5 + level / 2, df))
    if se > 0:
        p = float(2 * sps.t.sf(abs(diff) / se, df))
    else:
        p = 0.0 if diff != 0 else 1.0
    return Comparison(diff, se, float(df), diff - q * se, diff + q * se, p, level, (na, nb), s)


def holm(pvalues, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """(reject, adjusted p) of a family of p values by Holm's step-down method."""
    from statsmodels.stats.multitest import multipletests

    p = np.asarray(pvalues, dtype=float)
    if p.size == 0:
        return np.zeros(0, bool), np.zeros(0)
    reject, adjusted, _, _ = multipletests(p, alpha=alpha, method="holm")
    return reject, adjusted


def mean_interval(y, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lo, hi) of one CAS's grand mean with networks as a random effect: the same
    moments against a CAS that is 0 on every seed (Var = MS_net / (N S) + var(ybar_s) / S
    - MS_res / (N S))."""
    y = _grid(y)
    zero = np.zeros((1, y.shape[1]))
    c = paired_difference(y, zero, level)      # B = 0 pairs nothing away: A's own interval
    return c.diff, c.lo, c.hi
