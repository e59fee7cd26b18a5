"""dac.analysis.robustness on rows made from a formula: each condition's means, the paired
differences to the reference, Holm over the table, and the ranking check against ideal."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from dac.analysis import robustness

SEEDS = range(6)


def _rows():
    """NMAC = base(cas) + 0.5 (degraded) + traffic(seed) + network(train_seed); under
    `degraded` MVP's base jumps above VICASMulti's (the ranking changes), under `adsb` not."""
    rng = np.random.default_rng(0)
    traffic = {s: rng.normal(0, 0.3) for s in SEEDS}
    base = {"nocas": 10.0, "vicas_multi": 2.0, "mvp": 3.0, "corrected_closest": 1.0}
    rows = []
    for level in ("ideal", "adsb", "degraded"):
        for cas, b in base.items():
            if level == "degraded" and cas == "mvp":
                b = 1.5
            nets = (0, 1, 2) if cas.startswith("corrected") else (None,)
            for s in SEEDS:
                for n in nets:
                    over = f"cas={cas} rate=40 seed={s} sim/surveillance={level}"
                    rows.append({"cas": cas, "rate": 40.0, "seed": s,
                                 "train_seed": np.nan if n is None else n,
                                 "nmac_paper": b + (0.5 if level == "degraded" else 0.0)
                                 + traffic[s] + (0.0 if n is None else 0.05 * (n - 1))
                                 + rng.normal(0, 0.01),
                                 "overrides": over})
    return robustness.tidy(pd.DataFrame(rows))


def test_levels_and_shares_are_read_from_the_overrides():
    rows = robustness.tidy(pd.DataFrame({"overrides": [
        "cas=mvp sim/surveillance=adsb sim.equipage.fraction=0.3", "cas=mvp"]}))
    assert rows["level"].tolist() == ["adsb", "ideal"]
    assert rows["unequipped"].tolist() == [0.3, 0.0]


def test_the_table_has_each_mean_the_paired_difference_and_the_ranking_check():
    t = robustness.table(_rows())
    cell = t[(t["level"] == "adsb") & (t["cas"] == "corrected_closest")].iloc[0]
    assert cell["mean"] == pytest.approx(1.0 + np.mean(
        [v for v in (_rows().query("level == 'adsb' and cas == 'corrected_closest'")
                     ["nmac_paper"] - 1.0)]), abs=1e-9)
    # paired by seed the traffic cancels: corrected - vicas = -1 within the small noise
    assert cell["diff"] == pytest.approx(-1.0, abs=0.05)
    assert cell["diff_lo"] < -1.0 < cell["diff_hi"] and cell["significant"]
    ranks = t[t["level"] == "ideal"].set_index("cas")["rank"]
    assert ranks.to_dict() == {"corrected_closest": 1, "vicas_multi": 2, "mvp": 3, "nocas": 4}
    as_ideal = t.groupby("level")["ranking_as_ideal"].first()
    assert as_ideal.to_dict() == {"adsb": True, "degraded": False, "ideal": True}
    assert t["p"].notna().sum() == 9 and t["p_holm"].notna().sum() == 9   # 3 CAS x 3 levels
    assert (t["p_holm"].dropna() >= t["p"].dropna()).all()


def test_the_figure_is_written(tmp_path):
    robustness.plot(robustness.table(_rows()), tmp_path)
    assert (tmp_path / "surveillance.png").exists()
