"""dac.analysis.budget, the verdict's symmetric rule, on synthetic run rows made from a
formula: the choice against a brute force worked by hand, and one test per kind of mutation
that would bias the verdict (choosing on the reported seeds, skipping the grid's last point,
a strict comparison at the budget, a tie on one axis broken by the wrong key, a CAS treated
differently, Holm applied per row instead of over the table). Also the verdict preset's
commands and plan (dac.frontier)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pandas as pd
import pytest

from dac.analysis import budget, stats
from dac.analysis.results import result_keys
from dac.core.config import ConfigError, compose

X, Y = budget.X, budget.Y


def rows_from(points: dict, splits=("tune", "report"), seeds=None, networks=None,
              noise=None, rate=40.0) -> pd.DataFrame:
    """Run rows of every (cas, knob) in `points` ({cas: {knob: (route, nmac)}}) on both
    splits: every run at its setting's value plus `noise(split, cas, knob, net, seed)` (a
    pair added to (route, nmac)); networks only for CAS named corrected_*."""
    seeds = seeds or {"tune": [100, 101], "report": [0, 1, 2]}
    out = []
    for split in splits:
        for cas, settings in points.items():
            nets = (networks or [0, 1]) if cas.startswith("corrected_") else [np.nan]
            for knob, (route, nmac) in settings.items():
                for net, seed in itertools.product(nets, seeds[split]):
                    dr, dn = noise(split, cas, knob, net, seed) if noise else (0.0, 0.0)
                    out.append({"split": split, "cas": cas, "knob": knob, "rate": rate,
                                "seed": seed, "train_seed": net, X: route + dr, Y: nmac + dn})
    return pd.DataFrame(out)


def route_budgets(*values, rate=40.0):
    return {"route": {rate: list(values)}}


def nmac_budgets(*values, rate=40.0):
    return {"nmac": {rate: list(values)}}


def _knob(r):
    return None if pd.isna(r["knob"]) else r["knob"]


def picked(choices, cas, budget_value=None):
    c = choices[choices["cas"] == cas]
    if budget_value is not None:
        c = c[c["budget"] == budget_value]
    assert len(c) == 1
    return _knob(c.iloc[0])


# a CAS's knob grid as a formula: knob k in 1..5, route 1 + 0.1 k, NMAC 10 / k (a longer
# route buys a lower NMAC), grid order = label order = row order
FORMULA = {f"k={k}": (1.0 + 0.1 * k, 10.0 / k) for k in range(1, 6)}


def test_the_rule_by_hand():
    """Worked by hand from FORMULA: routes 1.1 .. 1.5, NMAC 10, 5, 3.33, 2.5, 2."""
    rows = rows_from({"vicas_multi": FORMULA})
    ch = budget.choose(rows, {"route": {40.0: [1.05, 1.25, 1.45, 9.0]},
                              "nmac": {40.0: [1.0, 4.0, 10.0]}})
    got = {(r["direction"], r["budget"]): _knob(r) for _, r in ch.iterrows()}
    assert got == {("route", 1.05): None,         # no setting's route is 1.05 or less
                   ("route", 1.25): "k=2",        # k=1, 2 within; k=2 has the lower NMAC
                   ("route", 1.45): "k=4",
                   ("route", 9.0): "k=5",
                   ("nmac", 1.0): None,           # no setting's NMAC is 1 or less
                   ("nmac", 4.0): "k=3",          # k=3, 4, 5 within; k=3 the shortest route
                   ("nmac", 10.0): "k=1"}         # k=1's NMAC is exactly 10: within
    none = ch[ch["knob"].isna()]
    assert (none["status"] == "no setting within the budget").all()
    assert (ch.loc[ch["knob"].notna(), "status"] == "chosen").all()


def _brute_force(rows, direction, budget_value, cas):
    """The rule written the slow way: every setting's held-out mean by hand."""
    limit, objective = budget.DIRECTIONS[direction]
    best = None
    tune = rows[(rows["split"] == "tune") & (rows["cas"] == cas)]
    for knob in sorted(set(tune["knob"])):
        g = tune[tune["knob"] == knob]
        m_limit = sum(g[limit]) / len(g)
        m_obj = sum(g[objective]) / len(g)
        if m_limit <= budget_value:
            key = (m_obj, m_limit, knob)
            best = key if best is None or key < best else best
    return None if best is None else best[2]


@pytest.mark.parametrize("seed", range(6))
def test_the_rule_against_a_brute_force_on_random_grids(seed):
    """Random grids with values on a coarse lattice (so ties happen), noisy runs."""
    rng = np.random.default_rng(seed)
    points = {cas: {f"s={i}": (float(rng.choice([1.1, 1.2, 1.3, 1.5])),
                               float(rng.choice([1.0, 2.0, 3.0])))
                    for i in range(rng.integers(2, 8))}
              for cas in ("vicas_multi", "mvp", "corrected_closest")}
    rows = rows_from(points, noise=lambda *a: (0.0, 0.0))
    rows[Y] += rng.choice([0.0, 0.5], size=len(rows))     # some noise, some exact ties
    budgets = {"route": {40.0: [1.05, 1.2, 1.3, 1.6]}, "nmac": {40.0: [1.0, 2.5, 9.0]}}
    ch = budget.choose(rows, budgets)
    assert len(ch) == 3 * 7
    for _, r in ch.iterrows():
        assert _knob(r) == _brute_force(rows, r["direction"], r["budget"], r["cas"]), \
            r.to_dict()


def test_the_choice_is_made_on_the_held_out_seeds_not_the_reported_ones():
    """One formula, the two splits differing only by noise: on the held-out seeds k=2 looks
    safer than k=3, on the reported seeds k=3 (both within the budget 1.35). The rule must
    take k=2; read on the reported seeds it is then k=2's reported NMAC."""
    def noise(split, cas, knob, net, seed):
        flip = {("tune", "k=2"): -2.0, ("report", "k=3"): -2.0}
        return 0.0, flip.get((split, knob), 0.0)

    rows = rows_from({"vicas_multi": FORMULA, "corrected_closest": FORMULA}, noise=noise)
    for direction, value in (("route", 1.35), ("nmac", 3.1)):
        ch = budget.choose(rows, {direction: {40.0: [value]}})
        for cas in ("vicas_multi", "corrected_closest"):
            assert picked(ch, cas) == "k=2"        # on the reported seeds it would be k=3
    table = budget.verdict(rows, route_budgets(1.35))
    r = table[table["cas"] == "vicas_multi"].iloc[0]
    assert r["knob"] == "k=2" and r[Y] == pytest.approx(5.0)      # k=2 as reported: 10 / 2
    assert r["tune_nmac"] == pytest.approx(3.0)                   # as held out: 5 - 2


def test_the_mirror_on_held_out_seeds():
    """NMAC budget 3.5: held out, k=3 (3.33) and k=2 (5 - 2 = 3) are within and k=2 is the
    shorter; reported, k=2 is 5 (outside) and k=3 is within. The rule takes k=2."""
    def noise(split, cas, knob, net, seed):
        return 0.0, (-2.0 if (split, knob) == ("tune", "k=2") else 0.0)

    rows = rows_from({"mvp": FORMULA}, noise=noise)
    table = budget.verdict(rows, nmac_budgets(3.5))
    r = table.iloc[0]
    assert r["knob"] == "k=2"
    assert r["within_on_report"] is not None and not r["within_on_report"]  # 5 > 3.5


def test_the_last_point_of_the_grid_is_considered():
    """The best feasible setting is the grid's last (last in row order and in label order)."""
    points = {"vicas_multi": {"k=1": (1.1, 9.0), "k=2": (1.2, 8.0), "k=9": (1.3, 1.0)}}
    rows = rows_from(points)
    assert picked(budget.choose(rows, route_budgets(1.3)), "vicas_multi") == "k=9"
    # the mirror: the last point is the only one within the NMAC budget
    assert picked(budget.choose(rows, nmac_budgets(1.0)), "vicas_multi") == "k=9"
    # and the last CAS (by name) is tuned too
    rows = rows_from({**points, "zz_cas": points["vicas_multi"]})
    assert picked(budget.choose(rows, route_budgets(1.3)), "zz_cas") == "k=9"


@pytest.mark.parametrize("direction,value,knob", [("route", 1.25, "k=b"), ("nmac", 2.5, "k=b")])
def test_a_setting_exactly_at_the_budget_is_within_it(direction, value, knob):
    """k=b sits exactly on the budget (route 1.25 / NMAC 2.5, the held-out mean of equal
    runs): it is feasible, and the better of the two."""
    points = {"vicas_multi": {"k=a": (1.0, 5.0), "k=b": (1.25, 2.5)}}
    rows = rows_from(points)
    assert rows.loc[rows["knob"] == "k=b", X].eq(1.25).all()
    ch = budget.choose(rows, {direction: {40.0: [value]}})
    assert picked(ch, "vicas_multi") == knob


def test_a_tie_on_one_axis_goes_to_the_better_other_axis():
    """Equal held-out NMAC: the shorter route wins (the other is dominated), whatever the
    label or row order; equal route under an NMAC budget: the lower NMAC wins."""
    points = {"vicas_multi": {"k=a": (1.4, 2.0), "k=b": (1.2, 2.0), "k=c": (1.1, 6.0)}}
    rows = rows_from(points)
    assert picked(budget.choose(rows, route_budgets(1.5)), "vicas_multi") == "k=b"
    assert picked(budget.choose(rows.iloc[::-1], route_budgets(1.5)), "vicas_multi") == "k=b"
    points = {"mvp": {"k=a": (1.2, 3.0), "k=b": (1.2, 2.0), "k=c": (1.5, 1.0)}}
    rows = rows_from(points)
    assert picked(budget.choose(rows, nmac_budgets(3.0)), "mvp") == "k=b"
    # and the best CAS of a budget: a tie in held-out NMAC goes to the shorter route
    rows = rows_from({"corrected_sector": {"k=a": (1.4, 2.0)},
                      "vicas_sum": {"k=a": (1.3, 2.0)}})
    table = budget.verdict(rows, route_budgets(1.5))
    assert set(table["best"]) == {"vicas_sum"}


def test_every_cas_gets_the_same_rule():
    """The same runs under any CAS name get the same choice, the same reading and the same
    role in the comparison; every CAS present is tuned at every budget."""
    names = ["vicas_multi", "vicas_closest", "corrected_closest", "corrected_sector", "mvp",
             "anything"]
    rng = np.random.default_rng(5)
    base = rows_from({"x": FORMULA}, networks=[0])   # one network: the same runs for all
    base[Y] += rng.normal(0, 0.1, len(base))
    frames = []
    for i, cas in enumerate(names):
        f = base.copy()
        f["cas"] = cas
        f["train_seed"] = 0 if cas.startswith("corrected_") else np.nan
        f[Y] += 0.01 * i                       # a fixed shift: the order of the CAS is known
        frames.append(f)
    rows = pd.concat(frames, ignore_index=True)
    budgets = {"route": {40.0: [1.25, 1.45]}, "nmac": {40.0: [4.0]}}
    table = budget.verdict(rows, budgets)
    assert len(table) == len(names) * 3
    for _, g in table.groupby(["direction", "budget"]):
        assert g["knob"].nunique() == 1 and set(g["cas"]) == set(names)
    route = table[table["direction"] == "route"]
    assert set(route["best"]) == {"vicas_multi"}           # the lowest shift, whatever its kind
    renamed = rows.replace({"cas": {"vicas_multi": "zz", "anything": "vicas_multi"}})
    t2 = budget.verdict(renamed, budgets)
    assert set(t2.loc[t2["direction"] == "route", "best"]) == {"zz"}


def test_the_reading_uses_networks_as_a_random_effect_on_the_reported_seeds():
    def noise(split, cas, knob, net, seed):
        return 0.0, 0.3 * net + 0.1 * seed if split == "report" else 0.0

    rows = rows_from({"corrected_closest": FORMULA}, noise=noise, networks=[0, 1, 2])
    table = budget.verdict(rows, route_budgets(1.25))
    r = table.iloc[0]
    report = rows[(rows["split"] == "report") & (rows["knob"] == "k=2")]
    grid = report.pivot_table(index="train_seed", columns="seed", values=Y).to_numpy()
    mean, lo, hi = stats.mean_interval(grid)
    assert (r["networks"], r["seeds"]) == (3, 3)
    assert r[Y] == pytest.approx(mean) and r[f"{Y}_lo"] == pytest.approx(lo)
    assert r[f"{Y}_hi"] == pytest.approx(hi)


def test_the_differences_are_paired_by_seed_against_the_best_held_out_cas():
    """The best CAS is the held-out one (vicas_multi), though on the reported seeds mvp is
    lower: the difference is mvp - vicas_multi, negative, paired seed by seed."""
    def noise(split, cas, knob, net, seed):
        traffic = 0.5 * seed                               # shared by every CAS
        shift = {("tune", "mvp"): 1.0, ("report", "mvp"): -0.5}.get((split, cas), 0.0)
        return 0.0, traffic + shift + (0.05 * (seed % 2) if cas == "mvp" else 0.0)

    rows = rows_from({"vicas_multi": FORMULA, "mvp": FORMULA}, noise=noise,
                     seeds={"tune": [100, 101], "report": [0, 1, 2, 3]})
    table = budget.verdict(rows, route_budgets(1.25))
    assert set(table["best"]) == {"vicas_multi"}
    m = table[table["cas"] == "mvp"].iloc[0]
    rep = rows[(rows["split"] == "report") & (rows["knob"] == "k=2")]
    a = rep[rep["cas"] == "mvp"].sort_values("seed")[Y].to_numpy()
    b = rep[rep["cas"] == "vicas_multi"].sort_values("seed")[Y].to_numpy()
    c = stats.paired_difference(a, b)
    assert m["diff"] == pytest.approx(c.diff) and m["diff"] < 0
    assert (m["diff_lo"], m["diff_hi"], m["p"]) == pytest.approx((c.lo, c.hi, c.p))
    assert m["call"] == "mvp lower"                        # 4 seeds, a tiny paired spread
    assert table[table["cas"] == "vicas_multi"].iloc[0]["call"] == "best (held-out seeds)"
    assert table["lowest_on_report"].sum() == 1 and m["lowest_on_report"]


def test_holm_is_applied_over_every_comparison_of_the_table():
    """Several rates and budgets: the adjusted p values are Holm's over all the table's p
    values at once (not per rate or budget), so adding comparisons raises them."""
    rng = np.random.default_rng(2)
    frames = []
    for rate in (40.0, 60.0):
        def noise(split, cas, knob, net, seed, rate=rate):
            return 0.0, rng.normal(0, 0.4) + (0.3 if cas == "mvp" else 0.0)
        frames.append(rows_from({"vicas_multi": FORMULA, "mvp": FORMULA,
                                 "corrected_closest": FORMULA}, noise=noise, rate=rate,
                                seeds={"tune": [100, 101], "report": list(range(6))}))
    rows = pd.concat(frames, ignore_index=True)
    budgets = {"route": {40.0: [1.25, 1.45], 60.0: [1.25, 1.45]},
               "nmac": {40.0: [4.0], 60.0: [4.0]}}
    table = budget.verdict(rows, budgets)
    tested = table[table["p"].notna()]
    assert len(tested) == 2 * 3 * 2                 # 2 rates x 3 budgets x 2 other CAS
    _, adjusted = stats.holm(tested["p"].to_numpy())
    assert tested["p_holm"].to_numpy() == pytest.approx(adjusted)
    one = budget.verdict(rows[rows["rate"] == 40.0], {d: {40.0: b[40.0]}
                                                      for d, b in budgets.items()})
    merged = tested.merge(one[one["p"].notna()], on=["direction", "rate", "budget", "cas"])
    assert len(merged) == 6
    assert (merged["p_holm_x"] >= merged["p_holm_y"] - 1e-12).all()
    assert (merged["p_holm_x"] > merged["p_holm_y"] + 1e-12).any()
    for _, r in tested.iterrows():
        significant = r["p_holm"] < 0.05
        assert (r["call"] != "no significant difference") == significant


def test_a_cas_without_a_feasible_setting_or_reported_rows_is_reported_as_such():
    rows = rows_from({"vicas_multi": FORMULA, "mvp": {"k=1": (2.0, 1.0)}})
    rows = rows[~((rows["split"] == "report") & (rows["knob"] == "k=5"))]
    table = budget.verdict(rows, route_budgets(1.5))
    assert table.set_index("cas").loc["mvp", "status"] == "no setting within the budget"
    assert table.set_index("cas").loc["vicas_multi", "status"] == \
        "not flown on the reported seeds"
    assert table.set_index("cas").loc["vicas_multi", "call"] == \
        "best (held-out seeds)"
    with pytest.raises(ValueError, match="split"):
        budget.verdict(rows.assign(split="grid"), route_budgets(1.5))


def test_budgets_by_rate():
    assert budget.budgets_by_rate([1.2, 1.5], [40, 60]) == {40: [1.2, 1.5], 60: [1.2, 1.5]}
    assert budget.budgets_by_rate({"40": [3], 60: [6]}, [40, 60]) == {40: [3.0], 60: [6.0]}
    with pytest.raises(ValueError, match="rate"):
        budget.budgets_by_rate({40: [3]}, [40, 60])


# ------------------------------------------------------------- the preset and its commands --

def test_the_verdict_preset_plan_and_commands():
    from dac import frontier

    cfg = compose(["experiment=verdict"])
    vd = frontier.verdict_settings(cfg)
    assert vd["rates"][:2] == [40, 60] and vd["seeds"] == list(range(10))
    assert vd["tune_seeds"] == [100, 101, 102, 103] and len(vd["networks"]) >= 5
    for cas in ("corrected_closest", "corrected_sector"):
        grid = vd["grids"][cas]
        assert {50.0, 100.0, 250.0, 500.0} <= set(grid["mdp.reward.w_conflict"])
        assert grid["cas.w_c"] == [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
    size = frontier.verdict_plan(cfg, ["experiment=verdict"])
    # 2 encodings x 4 tables x 5 networks; tune: 3 x 7 tables + 12 MVP + 2 x 28 x 2 networks,
    # on 4 seeds, at 5 rates
    assert size["networks"] == 40 and size["tables"] == 7
    assert size["runs"]["tune"] == 5 * 4 * (3 * 7 + 12 + 2 * 28 * 2)
    train = frontier.verdict_train_commands(cfg, ["experiment=verdict"])
    assert len(train) == 40 and all(c[-1].startswith("seed=") for c in train)
    # network by network: the tuning's two networks of every (encoding, table) come first
    assert {c[-1] for c in train[:16]} == {"seed=0", "seed=1"}
    assert len({tuple(c) for c in train}) == 40
    assert frontier.verdict_train_commands(cfg, ["experiment=verdict"], [2]) == train[16:24]
    two = ["experiment=verdict", "study.verdict.networks=[0,1]", "study.verdict.tune_networks=[0]"]
    keys = frontier.verdict_network_keys(compose(two), two)
    assert len(set(keys)) == 16     # as the airspace cells key the network they fly:
    flown = compose(["experiment=verdict", "sim=airspace", "cas=corrected_closest",
                     "mdp.reward.w_conflict=50.0", "cas.train_seed=0", "rate=40"])
    assert result_keys(flown)["network_key"] in keys
    assert frontier.verdict_stages(vd) == ["train", "tune", "report", "analysis"]
    with pytest.raises(ConfigError, match="study.verdict.stages"):
        frontier.verdict_settings(compose(["experiment=verdict",
                                           "study.verdict.stages=[train,fly]"]))
    tune = frontier.verdict_tune_commands(cfg, ["experiment=verdict"], 40)
    assert len(tune) == len(vd["grids"])
    for cmd in tune:
        assert "seed=100,101,102,103" in cmd and "sweep_id=verdict/tune" in cmd
        if "cas=corrected_closest" in cmd:
            assert "cas.train_seed=0,1" in cmd
            assert "mdp.reward.w_conflict=50.0,100.0,250.0,500.0" in cmd
    # the report flies what the rule chose (and the paper's settings), every network
    choices = pd.DataFrame([{"rate": 40, "cas": "corrected_closest", "status": "chosen",
                             "w_conflict": 250.0, "w_c": 0.02},
                            {"rate": 40, "cas": "corrected_closest", "status": "chosen",
                             "w_conflict": 250.0, "w_c": 0.02},
                            {"rate": 60, "cas": "mvp", "status": "chosen",
                             "lookahead_s": 20.0, "pz_margin": 1.5}])
    points = frontier.chosen_points(vd, choices, 40)
    assert points[0] == ("corrected_closest", {"mdp.reward.w_conflict": 250.0, "cas.w_c": 0.02})
    assert len(points) == 1 + len(vd["paper_settings"])
    report = frontier.verdict_report_commands(cfg, ["experiment=verdict"], 40, points[:1])
    assert "cas.train_seed=0,1,2,3,4" in report[0] and "seed=0,1,2,3,4,5,6,7,8,9" in report[0]
    assert "mdp.reward.w_conflict=250.0" in report[0] and "cas.w_c=0.02" in report[0]
    bad = compose(["experiment=verdict", "study.verdict.tune_seeds=[1,100]"])
    with pytest.raises(ConfigError, match="held out"):
        frontier.verdict_settings(bad)


def test_the_training_commands_key_the_committed_networks_and_an_airspace_cas_its_own():
    """Trained as `cas=<cas>`, the verdict's 40 networks keep the keys of the 40 committed
    ones (results/verdict/manifest.json, trained as `correction=<encoding>`); a corrected
    CAS whose config trains in the airspace (corrected_closest_airspace) gets networks keyed
    by that environment, not the ring's."""
    from omegaconf import open_dict

    from dac import frontier
    from dac.core.artifacts import config_hash
    from dac.core.config import PROJECT_ROOT
    from dac.correction.policy import network_key

    manifest = json.loads((PROJECT_ROOT / "results" / "verdict" / "manifest.json").read_text())
    cfg = compose(["experiment=verdict"])
    assert sorted(frontier.verdict_network_keys(cfg, ["experiment=verdict"])) \
        == sorted(manifest["networks"])
    over = ["experiment=verdict", "study.verdict.networks=[0]", "study.verdict.tune_networks=[0]"]
    one = compose(over)
    with open_dict(one):
        one.study.verdict.grids = {c: {"mdp.reward.w_conflict": [250.0], "cas.w_c": [0.05]}
                                   for c in ("corrected_closest_airspace", "corrected_closest")}
        one.study.verdict.paper_settings = {}
    train = frontier.verdict_train_commands(one, over)
    assert [c[c.index("dac.train") + 1] for c in train] == ["cas=corrected_closest_airspace",
                                                             "cas=corrected_closest"]
    airspace, ring = frontier.verdict_network_keys(one, over)
    assert airspace != ring and ring in manifest["networks"]
    flown = compose(["sim=airspace", "cas=corrected_closest_airspace",
                     "mdp.reward.w_conflict=250.0", "cas.train_seed=0"])
    assert flown.correction.env.kind == "airspace"
    assert config_hash(network_key(flown)) == airspace


def test_the_ablation_preset_flies_the_two_by_two_beside_vicas_multi_by_the_verdicts_rule():
    """experiment=ablation: the verdict's seeds, networks and budgets; only the CAS of
    `study.verdict.fly` (VICASMulti and the four corrected CAS of environment x encoder),
    no paper settings; its ring-trained closest networks are the verdict's committed ones
    (same keys), the three other cells train their own; a bad `fly` names the valid grids."""
    from dac import frontier
    from dac.core.config import PROJECT_ROOT

    verdict = frontier.verdict_settings(compose(["experiment=verdict"]))
    cfg = compose(["experiment=ablation"])
    ab = frontier.verdict_settings(cfg)
    assert list(ab["grids"]) == ["vicas_multi", "corrected_closest", "corrected_attention",
                                 "corrected_closest_airspace", "corrected_attention_airspace"]
    assert ab["paper_settings"] == {} and "fly" not in ab
    for key in ("seeds", "tune_seeds", "networks", "tune_networks"):
        assert ab[key] == verdict[key]
    for direction, by_rate in ab["budgets"].items():
        assert by_rate == {r: verdict["budgets"][direction][r] for r in ab["rates"]}
    assert ab["grids"]["vicas_multi"] == verdict["grids"]["vicas_multi"]
    keys = frontier.verdict_network_keys(cfg, ["experiment=ablation"])
    manifest = json.loads((PROJECT_ROOT / "results" / "verdict" / "manifest.json").read_text())
    assert len(set(keys)) == 20 and len(set(keys) & set(manifest["networks"])) == 5
    assert "fly" not in verdict and verdict["grids"].keys() >= {"vicas_sum", "mvp"}
    with pytest.raises(ConfigError, match="study.verdict.fly.*valid: vicas_multi"):
        frontier.verdict_settings(compose(["experiment=ablation",
                                           "study.verdict.fly=[vicas_multi,vicas_typo]"]))


def test_a_verdict_split_over_sittings_keeps_every_sittings_stage_times(tmp_path):
    from dac import frontier

    frontier.write_stage_times(tmp_path, {"runs": 1}, ["train", "tune"], [40],
                                   {"tune_rate40_s": 2165.3})
    frontier.write_stage_times(tmp_path, {"runs": 1}, ["train", "tune", "report"], [40],
                                   {"report_rate40_s": 5000.0})
    got = json.loads((tmp_path / "timings.json").read_text())
    assert got["report_rate40_s"] == 5000.0 and "tune_rate40_s" not in got
    assert [s["stages"] for s in got["sittings"]] == [["train", "tune"],
                                                      ["train", "tune", "report"]]
    assert got["sittings"][0]["tune_rate40_s"] == 2165.3 and "code_commit" in got["sittings"][0]
