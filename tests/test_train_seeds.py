"""Uncertainty across trained networks: the study's commands, the held-out w_c choice, and
the variance decomposition over networks x traffic seeds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from dac.analysis.results import write_parquet
from dac.analysis.summary import network_spread
from dac.core.config import ConfigError
from dac.study import choose_wc, stage_commands


def _args(cmds, stage):
    return [" ".join(c[2:]) for c in cmds[stage]]


def test_paper_study_trains_and_flies_three_networks():
    cmds = stage_commands(["experiment=paper"], {"corrected_closest": 0.02})
    train = _args(cmds, "train")
    assert len(train) == 6
    for enc in ("sector", "closest"):
        for k in range(3):
            assert sum(f"correction={enc}" in t and t.endswith(f"seed={k}") for t in train) == 1
    sweep = _args(cmds, "sweep")
    airspace = [c for c in sweep if "sim=airspace" in c and "cas=corrected_" in c]
    # experiment=paper sweeps the airspace in both simulator modes (study.modes)
    assert len(airspace) == 4 and all("cas.train_seed=0,1,2" in c for c in airspace)
    assert sum("sweep_id=paper/airspace_casim" in c for c in airspace) == 2
    assert any("cas=corrected_closest cas.w_c=0.02" in c for c in airspace)
    # the table CAS do not get the network axis
    assert all("train_seed" not in c for c in sweep if "vicas_multi" in c)
    # selection on held-out seeds only
    for c in _args(cmds, "select_wc"):
        assert "seed=100,101" in c and "cas.w_c=0.02,0.05,0.1" in c


def test_smoke_study_one_network_and_held_out_seeds_checked():
    cmds = stage_commands(["experiment=smoke"])
    assert len(_args(cmds, "train")) == 2
    assert all("cas.train_seed=0 " in c for c in _args(cmds, "sweep") if "corrected" in c)
    with pytest.raises(ConfigError, match="study.wc_selection.seeds"):
        stage_commands(["experiment=smoke", "study.wc_selection.seeds=[1]"])
    with pytest.raises(ConfigError, match="study.train_seeds"):
        stage_commands(["experiment=smoke", "study.train_seeds=0"])


def test_choose_wc_picks_the_lowest_mean(tmp_path):
    rows = []
    for cas, best in (("corrected_sector", 0.05), ("corrected_closest", 0.02)):
        for wc in (0.02, 0.05, 0.1):
            for seed in (100, 101):
                nmac = 1.0 + abs(wc - best) * 10 + 0.01 * seed
                rows.append({"cas": cas, "w_c": wc, "seed": seed, "rate": 60,
                             "nmac_paper": nmac, "train_seed": 0})
    for i, row in enumerate(rows):
        write_parquet(pd.DataFrame([row]), tmp_path / f"{i}" / "airspace.parquet")
    assert choose_wc(tmp_path, "nmac_paper") == {"corrected_sector": 0.05,
                                                 "corrected_closest": 0.02}
    with pytest.raises(ConfigError, match="metric"):
        choose_wc(tmp_path, "no_such_column")


def test_network_spread_recovers_known_components():
    """x[j, i] = a_j + b_i exactly: the variance components are var(a) and var(b) (ddof 1),
    no residual; the s.e. of the network and traffic means follow."""
    a = np.array([0.0, 1.0, 5.0])             # networks
    b = np.array([0.0, 0.1, 0.3, 0.2])        # traffic seeds
    rows = [{"cas": "corrected_closest", "rate": 20, "train_seed": j, "seed": i,
             "nmac_paper": a[j] + b[i]} for j in range(3) for i in range(4)]
    rows.append({"cas": "vicas_multi", "rate": 20, "train_seed": np.nan, "seed": 0,
                 "nmac_paper": 9.0})
    out = network_spread(pd.DataFrame(rows)).iloc[0]
    assert (out.networks, out.seeds) == (3, 4)
    assert out.var_networks == pytest.approx(a.var(ddof=1))
    assert out.var_traffic == pytest.approx(b.var(ddof=1))
    assert out.var_residual == pytest.approx(0.0, abs=1e-12)
    assert out.se_networks == pytest.approx(a.std(ddof=1) / np.sqrt(3))
    assert out["mean"] == pytest.approx(a.mean() + b.mean())
    assert out.dominant == "networks"


def test_networks_are_samples_in_the_report(tmp_path):
    """Rows of the same corrected cell flown by two networks keep one label (not two
    variants) and both count (neither is dropped as a repeat); the summary pools them."""
    from dac.analysis import summary as analysis

    for k, v in ((0, 1.0), (1, 3.0)):
        row = {"cas": "corrected_closest", "rate": 5, "seed": 0, "train_seed": k, "w_c": 0.05,
               "nmac_paper": v, "route_len_norm": 1.1,
               "overrides": f"sim=airspace cas=corrected_closest rate=5 seed=0 "
                            f"cas.train_seed={k}"}
        write_parquet(pd.DataFrame([row]), tmp_path / f"n{k}" / "airspace.parquet")
    df = analysis.load_kind(tmp_path, "airspace", verbose=False)
    assert len(df) == 2 and set(df["label"]) == {"CorrectedClosest"}
    summary = analysis.airspace_summary(df)
    assert summary["nmac_paper"].iloc[0] == pytest.approx(2.0)


def test_selection_runs_stay_out_of_the_reported_rows(tmp_path):
    """The study's w_c selection runs (held-out seeds, under wc_selection/) are read only
    when asked for: a reported cell and a selection cell at the same w_c never pool."""
    from dac.analysis import summary as analysis
    from dac.analysis.results import WC_SELECTION_DIR

    def row(seed, v):
        return {"cas": "corrected_closest", "rate": 20, "seed": seed, "train_seed": 0,
                "w_c": 0.02, "nmac_paper": v, "route_len_norm": 1.2,
                "overrides": f"sim=airspace cas=corrected_closest cas.w_c=0.02 rate=20 "
                             f"seed={seed} cas.train_seed=0"}

    write_parquet(pd.DataFrame([row(0, 1.0)]), tmp_path / "airspace" / "a" / "airspace.parquet")
    write_parquet(pd.DataFrame([row(100, 5.0)]),
                  tmp_path / WC_SELECTION_DIR / "b" / "airspace.parquet")
    reported = analysis.load_kind(tmp_path, "airspace", verbose=False)
    held_out = analysis.load_kind(tmp_path, "airspace", verbose=False, selection=True)
    assert list(reported["seed"]) == [0] and list(held_out["seed"]) == [100]
    assert analysis.airspace_summary(reported)["nmac_paper"].iloc[0] == pytest.approx(1.0)
    # the study writes its selection sweep there
    cmds = stage_commands(["experiment=paper"])
    assert all(f"sweep_id=paper/{WC_SELECTION_DIR}" in " ".join(c) for c in cmds["select_wc"])
