"""Frontiers, dominance and the tuning rule (dac.analysis.pareto) on points worked out by hand, and
the frontier experiment's plan (dac.frontier) counted by hand."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from dac.analysis import pareto
from dac.core.config import ConfigError, compose


def _summary(cas, rate, points, se_nmac=0.5, se_route=0.01):
    return pd.DataFrame([{"mode": "default", "cas": cas, "rate": rate, "knob": f"k={i}",
                          "route_len_norm": r, "route_len_norm_se": se_route,
                          "nmac_paper": n, "nmac_paper_se": se_nmac, "n": 3}
                         for i, (r, n) in enumerate(points)])


def test_frontier_drops_the_dominated_setting():
    s = _summary("a", 40, [(1.0, 10.0), (1.2, 5.0), (1.3, 6.0), (1.5, 2.0)])
    f = pareto.frontier(s)
    assert list(zip(f["route_len_norm"], f["nmac_paper"], strict=True)) == [
        (1.0, 10.0), (1.2, 5.0), (1.5, 2.0)]


def test_dominance_by_hand():
    a = _summary("a", 40, [(1.0, 4.0), (1.3, 1.0)])
    b = _summary("b", 40, [(1.1, 5.0), (1.4, 2.0)])
    fronts = pareto.frontier(pd.concat([a, b]))
    ab = pareto.dominance(fronts, "a", "b").iloc[0]
    assert ab["dominates"] and ab["covered"] == 2 and ab["n_b"] == 2
    # each of b's points: the route gap 0.1 over hypot(0.01, 0.01) beats the NMAC gap 1 over
    # hypot(0.5, 0.5): z = 0.1 / 0.01414 = 7.07
    assert ab["z"] == pytest.approx(0.1 / math.hypot(0.01, 0.01))
    ba = pareto.dominance(fronts, "b", "a").iloc[0]
    assert not ba["dominates"] and ba["covered"] == 0 and math.isnan(ba["z"])


def test_dominance_needs_every_point_covered():
    a = _summary("a", 40, [(1.0, 4.0), (1.3, 1.0)])
    b = _summary("b", 40, [(0.9, 9.0), (1.1, 5.0), (1.4, 2.0)])  # (0.9, 9): shorter than any a
    r = pareto.dominance(pareto.frontier(pd.concat([a, b])), "a", "b").iloc[0]
    assert not r["dominates"] and r["covered"] == 2 and r["n_b"] == 3 and math.isnan(r["z"])


def test_dominance_takes_the_strongest_dominating_point():
    # both of a's points dominate b's (1.1, 5): (1.0, 4.5) by z = 0.1 / hypot(0.01, 0.01) = 7.07
    # (route), (1.09, 2.0) by z = 3 / hypot(0.5, 0.5) = 4.24 (NMAC); the stronger counts
    a = _summary("a", 40, [(1.0, 4.5), (1.09, 2.0)])
    b = _summary("b", 40, [(1.1, 5.0)])
    r = pareto.dominance(pareto.frontier(pd.concat([a, b])), "a", "b").iloc[0]
    assert r["z"] == pytest.approx(0.1 / math.hypot(0.01, 0.01))


def test_dominance_with_one_seed_has_no_z():
    # single runs: the means dominate, but without an s.e. there is no evidence to score
    a = _summary("a", 40, [(1.0, 4.0)], se_nmac=float("nan"), se_route=float("nan"))
    b = _summary("b", 40, [(1.1, 5.0)], se_nmac=float("nan"), se_route=float("nan"))
    r = pareto.dominance(pareto.frontier(pd.concat([a, b])), "a", "b").iloc[0]
    assert r["dominates"] and r["covered"] == 1 and math.isnan(r["z"])


def test_dominance_z_uses_the_stronger_gap():
    # same route, NMAC lower by 2 with s.e. 0.5 each: z = 2 / hypot(0.5, 0.5) = 2.83
    a = _summary("a", 20, [(1.2, 3.0)])
    b = _summary("b", 20, [(1.2, 5.0)])
    r = pareto.dominance(pareto.frontier(pd.concat([a, b])), "a", "b").iloc[0]
    assert r["dominates"] and r["z"] == pytest.approx(2.0 / math.hypot(0.5, 0.5))


def test_choose_tuned_rule():
    tune = _summary("x", 40, [(1.2, 8.0), (1.25, 6.0), (1.5, 2.0)])
    ref = pd.DataFrame([{"mode": "default", "rate": 40, "route_len_norm": 1.3}])
    pick = pareto.choose_tuned(tune, "x", ref).iloc[0]
    assert pick["knob"] == "k=1" and pick["rule"].startswith("lowest NMAC")
    assert pick["reference_route"] == 1.3
    # "at most": a setting exactly at the reference's route qualifies
    assert pareto.choose_tuned(tune, "x", ref.assign(route_len_norm=1.25)).iloc[0]["knob"] == "k=1"
    # a reference shorter than every setting: the shortest route, and the rule says so
    ref_short = ref.assign(route_len_norm=1.1)
    pick = pareto.choose_tuned(tune, "x", ref_short).iloc[0]
    assert pick["knob"] == "k=0" and pick["rule"].startswith("no setting")


def test_choose_tuned_ties_go_to_the_shorter_route():
    tune = _summary("x", 40, [(1.28, 6.0), (1.22, 6.0), (1.1, 9.0)])
    ref = pd.DataFrame([{"mode": "default", "rate": 40, "route_len_norm": 1.3}])
    assert pareto.choose_tuned(tune, "x", ref).iloc[0]["knob"] == "k=1"


def test_knob_rows_and_summary():
    rows = pd.DataFrame([
        {"cas": "mvp", "rate": 40, "seed": s, "nmac_paper": n, "route_len_norm": r,
         "overrides": f"sim=airspace cas=mvp cas.lookahead_s=20 cas.pz_margin=1.2 seed={s}"}
        for s, n, r in ((0, 1.0, 1.1), (1, 3.0, 1.3))] + [
        {"cas": "vicas_multi", "rate": 40, "seed": 0, "nmac_paper": 7.0, "route_len_norm": 2.0,
         "overrides": "cas=vicas_multi mdp.reward.w_conflict=50.0 seed=0"}])
    grids = {"mvp": {"cas.lookahead_s": [10.0, 20.0], "cas.pz_margin": [1.2]},
             "vicas_multi": {"mdp.reward.w_conflict": [50.0]}}
    k = pareto.knob_rows(rows, grids)
    assert list(k["knob"]) == ["lookahead_s=20 pz_margin=1.2"] * 2 + ["w_conflict=50"]
    assert k["lookahead_s"].iloc[0] == 20.0 and math.isnan(k["lookahead_s"].iloc[2])
    s = pareto.knob_summary(k, grids).set_index("cas")
    # mean of 1 and 3 is 2; s.e. = sd (sqrt 2) / sqrt(2) = 1
    assert s.loc["mvp", "nmac_paper"] == 2.0 and s.loc["mvp", "nmac_paper_se"] == pytest.approx(1.0)
    assert s.loc["mvp", "n"] == 2 and s.loc["vicas_multi", "w_conflict"] == 50.0


def test_frontier_plan_counted_by_hand():
    from dac import frontier

    cfg = compose(["experiment=frontier"])
    size = frontier.plan(cfg, ["experiment=frontier"])
    # per rate, tune (2 held-out seeds): VICASMulti 7 + MVP 4 x 3 + the reference 1 settings;
    # grid (3 seeds): 3 table CAS x 7 + 2 corrected x 7 + MVP 12, plus the reference with
    # networks 1 and 2
    assert size["runs"]["tune"] == 5 * 2 * (7 + 12 + 1)
    assert size["runs"]["grid"] == 5 * 3 * (3 * 7 + 2 * 7 + 12 + 2)
    # 7 tables; networks: 2 first networks + 2 more for the reference + 2 x 3 on the tuned table
    assert size["tables"] == 7 and size["networks"] == 10


def test_frontier_rates_run_in_order_and_seeds_held_out():
    from dac import frontier

    cfg = compose(["experiment=frontier"])
    assert list(frontier.settings(cfg)["rates"])[:2] == [20, 40]
    cmds = frontier.rate_commands(cfg, ["experiment=frontier"], 20)
    tune_seeds = {a for c in cmds["tune"] for a in c if a.startswith("seed=")}
    grid_seeds = {a for c in cmds["grid"] for a in c if a.startswith("seed=")}
    assert tune_seeds == {"seed=100,101"} and grid_seeds == {"seed=0,1,2"}
    # float knobs keep their point (an int 50 would key a second copy of the paper's table)
    assert "mdp.reward.w_conflict=15.0,25.0,50.0,100.0,250.0,500.0,1500.0" in cmds["grid"][0]
    bad = compose(["experiment=frontier", "study.frontier.tune_seeds=[2,100]"])
    with pytest.raises(ConfigError, match="study.frontier.tune_seeds"):
        frontier.settings(bad)


def test_report_reads_a_run_and_applies_the_rule(tmp_path):
    from test_notebooks import write_frontier_results

    root = write_frontier_results(tmp_path / "frontier")
    out = pareto.report(root)
    tuned = out["tuned"].set_index(["cas", "rate"])
    # the fixture's settings i = 0, 1 have route 1.05 + 0.05 i + 0.01 rate / 10 and NMAC
    # rate / (1 + i): at the reference's route (CorrectedClosest w_c = 0.05, i = 1) both
    # qualify, so the lower NMAC (i = 1) is chosen for VICASMulti and for MVP
    assert tuned.loc[("vicas_multi", 40), "knob"] == "w_conflict=50"
    assert tuned.loc[("mvp", 40), "knob"] == "lookahead_s=20 pz_margin=1.2"
    # reported on the reported seeds (0, 1), not the held-out one
    assert (out["tuned"]["n"] == 2).all()
    rows = set(out["comparison"]["row"])
    assert {"VICASMulti, the paper's weights", "VICASMulti, tuned", "MVP, tuned"} <= rows


def test_tuned_table_study_skips_its_figures_and_study_report_is_checked():
    from dac import frontier, study

    cfg = compose(["experiment=frontier"])
    cmd = frontier.tuned_table_command(cfg, ["experiment=frontier"],
                                       {"mdp.reward.w_conflict": 100.0})
    assert "study.report=false" in cmd and "mdp.reward.w_conflict=100.0" in cmd
    assert study.stage_commands(["study.report=false"])["figures"] == []
    assert len(study.stage_commands([])["figures"]) == 1
    with pytest.raises(ConfigError, match="study.report"):
        study.check_study_keys(compose(["study.report=3"]).study)


def test_casim_comparison_flies_the_comparison_settings_in_the_authors_mode():
    from dac import frontier

    cfg = compose(["experiment=frontier"])
    choice = {"vicas_multi": pd.DataFrame([{"rate": 20, "w_conflict": 250.0}]),
              "mvp": pd.DataFrame([{"rate": 20, "lookahead_s": 10.0, "pz_margin": 1.2}])}
    cmds = frontier.casim_commands(cfg, ["experiment=frontier"], 20, choice)
    args = [set(c) for c in cmds]
    for a in args:
        assert {"sim.casim.shared_sensor=true", "sim.casim.unwrapped_heading_error=true",
                "sim.casim.dest_scale=route", "seed=0,1,2", "rate=20",
                "sweep_id=frontier/casim"} <= a
        assert not any(x.startswith("cas.w_c=training") for x in a)
    # VICASMulti at the paper's weights and at the tuned ones; MVP's default (10 s x 1.2, the
    # tuned one here) once; the reference with every network
    multi = sorted(x for a in args if "cas=vicas_multi" in a for x in a
                   if x.startswith("mdp.reward.w_conflict="))
    assert multi == ["mdp.reward.w_conflict=250.0", "mdp.reward.w_conflict=50.0"]
    assert sum("cas=mvp" in a for a in args) == 1
    ref = [a for a in args if "cas=corrected_closest" in a]
    assert len(ref) == 1 and {"cas.w_c=0.05", "cas.train_seed=0,1,2"} <= ref[0]
    off = compose(["experiment=frontier", "study.frontier.casim_comparison=false"])
    assert frontier.casim_commands(off, [], 20, choice) == []
    # per rate: (default + tuned) x 3 seeds for VICASMulti and MVP, 3 seeds x 3 networks for
    # the reference
    assert frontier.plan(cfg, ["experiment=frontier"])["runs"]["casim"] == 5 * (6 + 6 + 9)


def test_report_sets_the_casim_comparison_beside_ours(tmp_path):
    from test_notebooks import _write, write_frontier_results

    root = write_frontier_results(tmp_path / "frontier")
    grid = sorted((root / "grid").rglob("airspace.parquet"))
    # the comparison settings flown again with the authors' simulator behaviours, NMAC + 10
    for path in grid:
        df = pd.read_parquet(path)
        knob = path.parent.name
        keep = ("w_conflict=50.0" in knob or "w_c=0.05" in knob
                or ("lookahead_s=10.0" in knob and "pz_margin=1.2" in knob)
                or "lookahead_s=20.0" in knob and "pz_margin=1.2" in knob)
        if df["cas"].iloc[0] in ("vicas_multi", "mvp", "corrected_closest") and keep:
            df = df.assign(nmac_paper=df["nmac_paper"] + 10.0, casim_shared_sensor=True)
            _write(df, root / "casim" / path.parent.name / "airspace.parquet")
    comp = pareto.report(root)["comparison"]
    assert set(comp["mode"]) == {"default", "casim"}
    for row in ("VICASMulti, the paper's weights", "CorrectedClosest, the paper's table",
                "VICASMulti, tuned", "MVP, tuned"):
        both = comp[(comp["row"] == row) & (comp["rate"] == 40)].set_index("mode")
        assert set(both.index) == {"default", "casim"}, row
        assert both.loc["casim", "nmac_paper"] == pytest.approx(
            both.loc["default", "nmac_paper"] + 10.0), row
        assert both.loc["casim", "knob"] == both.loc["default", "knob"]


def _point(nmac, route, se_n=0.1, se_r=0.01, **kw):
    return {"nmac_paper": nmac, "nmac_paper_se": se_n, "route_len_norm": route,
            "route_len_norm_se": se_r, **kw}


@pytest.mark.parametrize("nmac, route, words", [
    (1.0, 1.10, "dominates"), (3.0, 1.30, "dominated"), (1.0, 1.30, "safer, longer"),
    (3.0, 1.10, "shorter, less safe"), (2.1, 1.10, "as safe, shorter"),
    (1.0, 1.21, "as short, safer"), (2.1, 1.30, "as safe, longer"),
    (3.0, 1.19, "as short, less safe"), (1.9, 1.21, "no clear difference")])
def test_versus_by_hand(nmac, route, words):
    """Against a base at NMAC 2.0 / route 1.2 (s.e. 0.1 / 0.01 on both sides, so a pooled
    s.e. of 0.1414 / 0.01414): gaps of 1.0 and 0.1 are 7.07 s.e. (clear), 0.1 and 0.01 are
    0.71 s.e. (not)."""
    got = pareto.versus(_point(nmac, route), _point(2.0, 1.2))
    assert got["versus"] == words
    assert got["z_nmac"] == pytest.approx((2.0 - nmac) / math.hypot(0.1, 0.1))
    assert got["z_route"] == pytest.approx((1.2 - route) / math.hypot(0.01, 0.01))


def test_against_tuned_compares_within_a_rate_and_mode():
    rows = pd.DataFrame([
        {"row": "VICASMulti, tuned", "cas": "vicas_multi", "mode": "default", "rate": 20,
         "rule": "r", **_point(2.0, 1.2)},
        {"row": "CorrectedClosest, the tuned table", "cas": "corrected_closest",
         "mode": "default", "rate": 20, "rule": None, **_point(1.0, 1.1)},
        {"row": "VICASMulti, tuned", "cas": "vicas_multi", "mode": "casim", "rate": 20,
         "rule": "r", **_point(0.5, 1.0)},
        {"row": "CorrectedClosest, the tuned table", "cas": "corrected_closest",
         "mode": "default", "rate": 60, "rule": None, **_point(1.0, 1.1)},
        {"row": "MVP, tuned", "cas": "mvp", "mode": "casim", "rate": 20, "rule": "r",
         **_point(0.9, 1.5, se_n=0.0, se_r=0.0)}])
    out = pareto.against_tuned(rows)
    assert list(out["versus"]) == ["", "dominates", "", "", "dominated"]
    assert out["z_route"].iloc[4] == pytest.approx(-0.5 / 0.01)
    assert math.isnan(out["z_nmac"].iloc[3])      # no tuned VICASMulti at rate 60


def test_against_frontier_by_hand():
    """VICASMulti's frontier at rate 20: (route 1.1, NMAC 3), (1.2, 2), (1.4, 1); s.e. 0.5 on
    NMAC and 0.01 on route on every point (pooled: 0.707 and 0.01414)."""
    fronts = _summary("vicas_multi", 20, [(1.1, 3.0), (1.2, 2.0), (1.4, 1.0)])
    rows = pd.DataFrame([
        # behind (1.2, 2) and (1.1, 3): the stronger evidence is (1.1, 3)'s route gap
        {"row": "x", "cas": "corrected_closest", "mode": "default", "rate": 20,
         **_point(3.5, 1.3, se_n=0.5)},
        # beyond the frontier: it dominates (1.2, 2) and (1.4, 1)
        {"row": "y", "cas": "corrected_closest", "mode": "default", "rate": 20,
         **_point(1.0, 1.15, se_n=0.5)},
        {"row": "z", "cas": "vicas_multi", "mode": "default", "rate": 20, **_point(2, 1.2)},
        {"row": "w", "cas": "mvp", "mode": "casim", "rate": 20, **_point(9, 1.5)}])
    out = pareto.against_frontier(rows, fronts)
    z = max((3.5 - 3.0) / math.hypot(0.5, 0.5), (1.3 - 1.1) / math.hypot(0.01, 0.01))
    assert list(out["frontier_versus"]) == [
        f"dominated by k=0 (z {z:.1f})", "not dominated, dominates 2 of 3", "", ""]
