"""dac.analysis.robustness on rows made from a formula: each condition's means, the paired
differences to the reference, Holm over the table, and the ranking check against ideal."""

from __future__ import annotations

import json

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


# ---- the verdict-driven experiment (python -m dac.robustness experiment=surveillance) ----

GRIDS = {"vicas_multi": {"mdp.reward.w_conflict": [250.0, 1500.0]},
         "corrected_closest": {"mdp.reward.w_conflict": [100.0, 250.0],
                               "cas.w_c": [0.01, 0.02]}}
# the verdict's choices at two route budgets: the correction best at 1.3, the table at 1.5;
# VICASMulti's 1.5 choice (250) differs from its 1.3 one (1500), the correction's not
CHOICES = pd.DataFrame([
    {"direction": "route", "rate": 40.0, "budget": 1.3, "cas": "vicas_multi",
     "status": "chosen", "knob": "w_conflict=1500", "tune_nmac": 6.0, "tune_route": 1.3},
    {"direction": "route", "rate": 40.0, "budget": 1.3, "cas": "corrected_closest",
     "status": "chosen", "knob": "w_conflict=250 w_c=0.01", "tune_nmac": 2.7,
     "tune_route": 1.29},
    {"direction": "route", "rate": 40.0, "budget": 1.5, "cas": "vicas_multi",
     "status": "chosen", "knob": "w_conflict=250", "tune_nmac": 2.4, "tune_route": 1.41},
    {"direction": "route", "rate": 40.0, "budget": 1.5, "cas": "corrected_closest",
     "status": "chosen", "knob": "w_conflict=250 w_c=0.01", "tune_nmac": 2.7,
     "tune_route": 1.29}])
# NMAC per (cas, setting) under ideal; degraded adds 3 to the table at 250 only
BASE = {("vicas_multi", "mdp.reward.w_conflict=1500.0"): 6.0,
        ("vicas_multi", "mdp.reward.w_conflict=250.0"): 2.4,
        ("corrected_closest", "mdp.reward.w_conflict=250.0 cas.w_c=0.01"): 2.7,
        ("corrected_closest", "mdp.reward.w_conflict=100.0 cas.w_c=0.02"): 9.0,  # not chosen
        ("nocas", ""): 30.0}


def _raw():
    rng = np.random.default_rng(1)
    rows = []
    for (cas, knobs), nmac in BASE.items():
        for level in ("ideal", "degraded"):
            extra = 3.0 if level == "degraded" and knobs == "mdp.reward.w_conflict=250.0" else 0
            for s in SEEDS:
                for n in ((0, 1) if cas.startswith("corrected") else (None,)):
                    rows.append({
                        "cas": cas, "rate": 40.0, "seed": s,
                        "train_seed": np.nan if n is None else n,
                        "nmac_paper": nmac + extra + 0.2 * s + rng.normal(0, 0.02),
                        "route_len_norm": 1.3, "overrides": f"cas={cas} {knobs} "
                        f"rate=40 seed={s} sim/surveillance={level}"})
    return pd.DataFrame(rows)


def test_budget_rows_fly_each_choice_under_every_budget_that_chose_it():
    from dac.analysis import pareto

    rows = robustness.tidy(pareto.knob_rows(_raw(), {**GRIDS, "nocas": {}}))
    got = robustness.budget_rows(rows, robustness.with_best(CHOICES))
    per = got.groupby("budget").apply(lambda g: sorted(set(zip(g["cas"], g["knob"],
                                                               strict=True))),
                                      include_groups=False).to_dict()
    assert per == {
        "route ≤ 1.3": [("corrected_closest", "w_conflict=250 w_c=0.01"), ("nocas", ""),
                        ("vicas_multi", "w_conflict=1500")],
        "route ≤ 1.5": [("corrected_closest", "w_conflict=250 w_c=0.01"), ("nocas", ""),
                        ("vicas_multi", "w_conflict=250")]}
    # the reference is each budget's best on the held-out seeds (lowest tune NMAC)
    assert got.groupby("budget")["reference"].first().to_dict() == {
        "route ≤ 1.3": "corrected_closest", "route ≤ 1.5": "vicas_multi"}


def test_the_verdict_table_compares_with_each_budgets_best_and_says_where_it_holds():
    t = robustness.verdict_table(_raw(), GRIDS, robustness.with_best(CHOICES))
    t = t.set_index(["budget", "level", "cas"])
    # at 1.5 under ideal the table (2.4) is below the correction (2.7): the reference holds;
    # degraded lifts the table by 3: the correction is then significantly below it
    cell = t.loc[("route ≤ 1.5", "ideal", "corrected_closest")]
    assert cell["reference"] == "vicas_multi"
    assert cell["diff"] == pytest.approx(0.3, abs=0.03) and cell["significant"]
    assert bool(cell["reference_holds"])
    cell = t.loc[("route ≤ 1.5", "degraded", "corrected_closest")]
    assert cell["diff"] == pytest.approx(-2.7, abs=0.03) and cell["significant"]
    assert not bool(cell["reference_holds"]) and not bool(cell["ranking_as_ideal"])
    # at 1.3 the table flies w_conflict 1500, which degraded leaves alone: the ranking holds
    at13 = t.loc["route ≤ 1.3"]
    assert at13["reference_holds"].all() and at13["ranking_as_ideal"].all()
    assert at13.loc[("degraded", "vicas_multi"), "diff"] == pytest.approx(3.3, abs=0.03)
    assert t["networks"].max() == 2 and t["seeds"].min() == len(SEEDS)
    md = robustness.markdown(t.reset_index())
    assert "route ≤ 1.3" in md and "CorrectedClosest" in md


def _verdict_run(tmp_path, monkeypatch):
    """A verdict folder (its verdict.json) whose held-out rows are made from BASE."""
    import json

    from dac.analysis import budget

    (tmp_path / "verdict.json").write_text(json.dumps({"grids": GRIDS}))
    tune = []
    for (cas, knobs), nmac in BASE.items():
        if cas == "nocas":
            continue
        values = {key.rsplit(".", 1)[-1]: float(v)
                  for key, v in (t.split("=") for t in knobs.split())}
        label = " ".join(f"{k}={v:g}" for k, v in values.items())
        route = {"w_conflict=1500": 1.3, "w_conflict=250": 1.41}.get(label, 1.29)
        for s in (100, 101):
            for n in ((0, 1) if cas.startswith("corrected") else (np.nan,)):
                tune.append({"split": "tune", "cas": cas, "knob": label, "rate": 40.0,
                             "seed": s, "train_seed": n, "nmac_paper": nmac,
                             "route_len_norm": route, **values})
    monkeypatch.setattr(budget, "load_rows", lambda root, grids: pd.DataFrame(tune))
    return tmp_path


def test_the_experiment_flies_the_verdicts_held_out_choices(tmp_path, monkeypatch):
    from dac import robustness as driver
    from dac.core.config import compose

    root = _verdict_run(tmp_path, monkeypatch)
    argv = ["experiment=surveillance", f"study.surveillance.verdict={root}",
            "study.surveillance.rates=[40]",
            "study.surveillance.cas=[vicas_multi,corrected_closest,nocas]"]
    cfg = compose(argv)
    sv = driver.settings(cfg)
    picked = driver.choices(sv)
    points = driver.points(sv, picked, GRIDS, 40.0)
    assert points == [
        ("corrected_closest", {"mdp.reward.w_conflict": 250.0, "cas.w_c": 0.01}),
        ("vicas_multi", {"mdp.reward.w_conflict": 1500.0}),
        ("vicas_multi", {"mdp.reward.w_conflict": 250.0}), ("nocas", {})]
    cmds = driver.commands(cfg, argv, sv, 40.0, points)
    assert len(cmds) == 4
    for cmd in cmds:
        assert "sim/surveillance=ideal,adsb,degraded" in cmd
        assert "sim.equipage.fraction=0.0,0.1,0.3" in cmd
        assert "seed=0,1,2,3,4,5,6,7,8,9" in cmd and "sweep_id=surveillance/runs" in cmd
        assert ("cas.train_seed=0,1,2" in cmd) == ("cas=corrected_closest" in cmd)
    assert "mdp.reward.w_conflict=1500.0" in cmds[1] and "cas.w_c=0.01" in cmds[0]
    stress = driver.stress_commands(cfg, argv + ["sim.duration_s=300", "sim.dt=1.0"], sv,
                                    points)
    # an airspace-only key stays with the airspace runs; a key both simulators have goes on
    assert all("sim.duration_s=300" not in c and "sim.dt=1.0" in c for c in stress)
    assert all("sim.duration_s=300" in c for c in driver.commands(
        cfg, argv + ["sim.duration_s=300"], sv, 40.0, points))
    assert [c[4:6] for c in stress] == [["sim=stress", f"cas={c}"] for c, _ in points]
    for cmd in stress:
        assert "sim/surveillance=ideal,adsb,degraded" in cmd and "seed=0,1,2" in cmd
        assert "sweep_id=surveillance/stress" in cmd
        assert not any(a.startswith(("rate=", "sim.equipage")) for a in cmd)
        assert ("cas.train_seed=0,1,2" in cmd) == ("cas=corrected_closest" in cmd)
    # 9 conditions x 10 seeds: 3 networks for the correction, 1 for the others
    assert driver.plan(sv, picked, GRIDS)["runs"] == 90 * (3 + 1 + 1 + 1)
    assert driver.plan(sv, picked, GRIDS)["runs_per_rate"] == {"40": 540}
    # the stress test: 3 levels x 3 seeds, 3 networks for the correction
    assert driver.plan(sv, picked, GRIDS)["stress_cells"] == 9 * (3 + 1 + 1 + 1)
    record = json.loads(driver.write_record(tmp_path / "out", sv, picked).read_text())
    assert record["verdict_grids"] == GRIDS and len(record["choices"]) == 4


@pytest.mark.parametrize("override, match", [
    ("study.surveillance.levels=[ideal,foggy]", "valid: adsb, degraded, ideal"),
    ("study.surveillance.unequipped=[0.0,1.0]", r"in \[0, 1\)"),
    ("study.surveillance.cas=[nocas,vicas_sum]", "the verdict tuned only"),
    ("study.surveillance.rates=[60]", "rate 60 has no held-out rows"),
    ("study.surveillance.stages=[runs,fly]", "study.surveillance.stages")])
def test_bad_settings_name_the_key_and_the_valid_choices(tmp_path, monkeypatch, override,
                                                         match):
    from dac import robustness as driver
    from dac.core.config import ConfigError, compose

    root = _verdict_run(tmp_path, monkeypatch)
    cfg = compose(["experiment=surveillance", f"study.surveillance.verdict={root}",
                   "study.surveillance.cas=[vicas_multi,nocas]", override])
    with pytest.raises(ConfigError, match=match):
        driver.choices(driver.settings(cfg))


def test_a_missing_verdict_run_says_how_to_restore_it(tmp_path):
    from dac import robustness as driver
    from dac.core.config import ConfigError, compose

    cfg = compose(["experiment=surveillance", f"study.surveillance.verdict={tmp_path}/none"])
    with pytest.raises(ConfigError, match="restore verdict --runs"):
        driver.choices(driver.settings(cfg))


def test_an_ideal_fully_equipped_cell_is_the_verdicts_reported_cell():
    """The surveillance experiment's reference condition flies exactly the verdict's cell
    (same result key), so its rows can be checked against the verdict's."""
    from dac.analysis.results import result_keys
    from dac.core.config import compose

    cell = ["sim=airspace", "cas=corrected_closest", "mdp.reward.w_conflict=250.0",
            "cas.w_c=0.01", "cas.train_seed=0", "rate=40", "seed=3"]
    verdict = compose(["experiment=verdict", *cell, "sweep_id=verdict/report"])
    ideal = compose(["experiment=surveillance", *cell, "sim/surveillance=ideal",
                     "sim.equipage.fraction=0.0", "sweep_id=surveillance/runs"])
    noisy = compose(["experiment=surveillance", *cell, "sim/surveillance=adsb",
                     "sim.equipage.fraction=0.0", "sweep_id=surveillance/runs"])
    assert result_keys(ideal)["result_key"] == result_keys(verdict)["result_key"]
    assert result_keys(noisy)["result_key"] != result_keys(verdict)["result_key"]


def test_the_stress_table_averages_p_nmac_over_n_and_compares_per_budget():
    """P(NMAC) = base + 0.05 N: the per-run mean over N = 2..7 is base + 0.225; under
    degraded the table at 250 gains 0.2, below the correction's 0.1 lead otherwise."""
    base = {("vicas_multi", "mdp.reward.w_conflict=1500.0"): 0.30,
            ("vicas_multi", "mdp.reward.w_conflict=250.0"): 0.10,
            ("corrected_closest", "mdp.reward.w_conflict=250.0 cas.w_c=0.01"): 0.20,
            ("nocas", ""): 0.60}
    rng = np.random.default_rng(3)
    rows = []
    for (cas, knobs), b in base.items():
        for level in ("ideal", "degraded"):
            extra = 0.2 if level == "degraded" and knobs.endswith("=250.0") else 0.0
            for s in SEEDS:
                for net in ((0, 1) if cas.startswith("corrected") else (np.nan,)):
                    for n in range(2, 8):
                        rows.append({"cas": cas, "n_aircraft": n, "seed": s, "train_seed": net,
                                     "p_nmac": b + extra + 0.05 * n + 0.01 * s
                                     + rng.normal(0, 0.002),
                                     "overrides": f"sim=stress cas={cas} {knobs} seed={s} "
                                                  f"sim/surveillance={level}"})
    t = robustness.stress_table(pd.DataFrame(rows), GRIDS, robustness.with_best(CHOICES), 40)
    t = t.set_index(["budget", "level", "cas"])
    assert t.loc[("route ≤ 1.5", "ideal", "vicas_multi"), "mean"] == pytest.approx(
        0.10 + 0.225 + 0.01 * np.mean(list(SEEDS)), abs=2e-3)
    assert t.loc[("route ≤ 1.5", "ideal", "corrected_closest"), "diff"] == pytest.approx(
        0.10, abs=3e-3)
    cell = t.loc[("route ≤ 1.5", "degraded", "corrected_closest")]
    assert cell["diff"] == pytest.approx(-0.10, abs=3e-3) and not cell["reference_holds"]
    assert t.loc["route ≤ 1.3", "reference_holds"].all()
    assert set(t.reset_index()["rate"]) == {40.0}
