"""Results kept in the repository and the pages written from them (dac.publish,
dac.analysis.pages, dac.analysis.tables): an export round trip on a sweep made by hand, the
generated blocks, and the check CI runs on the real pages."""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pandas as pd
import pytest

from dac import publish
from dac.analysis import pages, results, tables
from dac.core.config import PROJECT_ROOT

RATES = (5, 40)
SEEDS = (0, 1, 2)


def _nmac(cas: str, rate: float, seed: int, casim: bool) -> float:
    """A formula the tables must reproduce: every cell has a known mean."""
    base = {"nocas": 10.0, "vicas_multi": 2.0, "corrected_closest": 1.0}[cas]
    return base * rate / 5 + (1.0 if casim else 0.0) + 0.1 * (seed - 1)


def _sweep(tmp_path):
    """A sweep folder as dac.run writes it: one parquet per cell, ours and CASIM rows, a
    corrected CAS over two networks, held-out w_c selection runs, the study's json files."""
    root = tmp_path / "multirun" / "toy"
    art = tmp_path / "artifacts" / "correction"
    art.mkdir(parents=True)
    for key in ("net0", "net1"):
        for suffix in publish.NETWORK_FILES:
            (art / f"{key}{suffix}").write_text(f"{key}{suffix}")

    def cell(folder, cas, rate, seed, casim=False, w_c=None, net=""):
        overrides = f"cas={cas} rate={rate} seed={seed}"
        row = {"cas": cas, "rate": float(rate), "seed": seed, "duration_s": 5000.0,
               "nmac_paper": _nmac(cas, rate, seed, casim), "route_len_norm": 1.0 + rate / 100,
               "casim_shared_sensor": casim, "network_key": net, "choice_cas": cas}
        if w_c is not None:     # as the study flies them: the weight, the network's seed
            row.update(w_c=w_c, train_seed=int(net[-1]))
            overrides += (f" cas.w_c={'training' if casim else w_c}"
                          f" cas.train_seed={net[-1]}")
        path = root / folder / f"cas={cas},rate={rate},seed={seed},{net}" / "airspace.parquet"
        results.write_parquet(results.with_config_columns(pd.DataFrame([row]), {},
                                                          overrides.split()), path)

    for rate in RATES:
        for seed in SEEDS:
            for casim in (False, True):
                mode = "airspace_casim" if casim else "airspace"
                cell(mode, "nocas", rate, seed, casim)
                cell(mode, "vicas_multi", rate, seed, casim)
                for net in ("net0", "net1"):
                    cell(mode, "corrected_closest", rate, seed, casim,
                         w_c=0.25 if casim else 0.05, net=net)
    for w in (0.02, 0.05):
        for seed in (100, 101):
            cell(f"{results.WC_SELECTION_DIR}/w{w}", "corrected_closest", 40, seed, w_c=w,
                 net="net0")
    (root / "timings.json").write_text(json.dumps({"solve_s": 1.5, "sweep_s": 20.0}))
    (root / "wc_selection.json").write_text(json.dumps({"chosen_w_c": {"corrected_closest":
                                                                        0.05}}))
    return root, tmp_path / "artifacts"


@pytest.fixture
def exported(tmp_path):
    source, artifacts = _sweep(tmp_path)
    out = publish.export("toy", source, artifacts, ["python -m dac.study toy"],
                         root=tmp_path / "results")
    return out


def test_export_keeps_every_run_the_networks_and_a_manifest(exported):
    m = json.loads((exported / tables.MANIFEST).read_text())
    assert m["kinds"] == {"airspace": 2 * 3 * 2 * 4, "airspace_selection": 4}
    assert m["networks"] == ["net0", "net1"] and m["commands"] == ["python -m dac.study toy"]
    assert m["timings"] == {"solve_s": 1.5, "sweep_s": 20.0}
    assert len(m["code_states"]) == 1 and m["code_states"][0]["rows"] == 52
    assert sorted(p.name for p in (exported / "networks").iterdir()) == sorted(
        f"{k}{s}" for k in ("net0", "net1") for s in publish.NETWORK_FILES)
    rows = pd.read_parquet(exported / "airspace.parquet")
    assert "path" not in rows and rows["source"].str.startswith("toy/airspace").all()


def test_the_headline_table_has_each_cells_mean_and_the_paper_beside_it(exported):
    md = tables.headline("toy", "nmac_paper", root=exported.parent)
    lines = md.splitlines()
    assert lines[0] == "| CAS | 5 | 40 |"
    row = next(line for line in lines if line.startswith("| CorrectedClosest"))
    cells = re.split(r"(?<!\\)\|", row)        # the columns; "\|" separates a cell's parts
    paper_40, ours_40, casim_40 = (c.strip() for c in cells[3].split("\\|"))
    # rate 40: 1.0 * 8 + 0.1 * (seed - 1) over seeds 0-2 and 2 networks = 8.00 in our mode,
    # CASIM adds 1; the paper's value first (dac.core.paper)
    se = np.std([-0.1, 0, 0.1] * 2, ddof=1) / np.sqrt(6)
    assert (ours_40, casim_40) == (f"8.00 ± {se:.2f}", f"9.00 ± {se:.2f}")
    assert paper_40 == "5.11"
    assert "w_c 0.05; CASIM: 0.25" in cells[1]


def test_the_selection_table_marks_the_chosen_weight(exported):
    md = tables.wc_selection("toy", root=exported.parent)
    chosen = [line for line in md.splitlines() if line.rstrip(" |").endswith("yes")]
    assert len(chosen) == 1 and "| 0.05 |" in chosen[0]


def test_pages_rewrite_their_blocks_and_a_hand_edit_is_caught(exported):
    gens = tables.generators(exported.parent)
    assert {"toy/nmac", "toy/route", "toy/wc_selection", "toy/code_state",
            "toy/stage_times"} <= set(gens)
    page = "# Toy\n\n<!-- dac:table toy/nmac -->\nstale\n<!-- /dac:table -->\n\nprose\n"
    new = pages.render(page, gens)
    assert "stale" not in new and "| CorrectedClosest" in new and new.endswith("prose\n")
    assert pages.render(new, gens) == new                              # idempotent
    edited = new.replace("8.00 ±", "8.01 ±", 1)
    assert edited != new and pages.render(edited, gens) == new         # the edit is undone
    with pytest.raises(pages.PageError, match="no generator for block"):
        pages.render("<!-- dac:table toy/nope -->\n<!-- /dac:table -->\n", gens)


def test_a_table_of_numbers_outside_a_block_is_a_stray():
    text = ("| CAS | 5 |\n|---|---|\n| A | 1.25 |\n\n"            # stray
            "| option | count |\n|---|---|\n| a | 3 |\n\n"          # integers only: fine
            "```\n| in | code |\n|---|---|\n| x | 2.5 |\n```\n"     # fenced: fine
            "<!-- dac:legacy hand-copied -->\n| L | 5 |\n|---|---|\n| B | 2.5 |\n"
            "<!-- /dac:legacy -->\n"
            "<!-- dac:table x/y -->\n| G | 5 |\n|---|---|\n| C | 3.5 |\n<!-- /dac:table -->\n")
    strays = pages.stray_tables(text, "p.md")
    assert [(s.line, s.text) for s in strays] == [(1, "| CAS | 5 |")]
    assert pages.legacy_blocks(text) == ["hand-copied"]


def test_restore_copies_the_committed_networks_into_the_cache(exported, tmp_path):
    cache = tmp_path / "fresh"
    done = publish.restore("toy", cache, root=exported.parent)
    assert len(done) == 6 and (cache / "correction" / "net1.pt").read_text() == "net1.pt"
    assert publish.restore("toy", cache, root=exported.parent) == []     # kept, not recopied


def test_the_committed_pages_are_what_the_committed_results_give():
    """CI's check: every generated block of README.md and docs/ regenerates unchanged from
    results/, and no table of numbers stands outside a block."""
    assert publish.render_pages(PROJECT_ROOT, tables.RESULTS_DIR, check=True) == 0


def test_every_committed_experiment_names_an_ancestor_commit():
    for m in sorted(tables.RESULTS_DIR.glob(f"*/{tables.MANIFEST}")):
        manifest = json.loads(m.read_text())
        for state in manifest["code_states"]:
            r = subprocess.run(["git", "merge-base", "--is-ancestor", state["code_commit"],
                                "HEAD"], cwd=PROJECT_ROOT, capture_output=True)
            assert r.returncode == 0, f"{m}: {state['code_commit']} is not an ancestor of HEAD"


def test_a_real_cell_exports_and_its_key_is_checked_against_todays_code(tmp_path, monkeypatch,
                                                                        in_process):
    """One airspace cell flown by dac.run, exported: its sampled row recomposes to the same
    result key; a row whose stored key differs (code that flew something else) is stale."""

    from dac.analysis.summary import load_kind

    out = tmp_path / "out"
    run = in_process("dac.run", ["-m", "sim=airspace", "cas=nocas", "sim.duration_s=20",
                                 "seed=0", "experiment=smoke", "sweep_id=cell",
                                 f"paths.outputs={out}"])
    assert run.returncode == 0, run.stderr[-2000:]
    exported = publish.export("cell", [out / "multirun" / "cell"], out / "artifacts",
                              ["dac.run ..."], root=tmp_path / "results")
    assert publish.stale_rows("cell", root=exported.parent) == []
    rows = pd.read_parquet(exported / "airspace.parquet")
    assert rows["code_commit"].iloc[0] == json.loads(
        (exported / tables.MANIFEST).read_text())["code_states"][0]["code_commit"]
    rows.assign(result_key="0" * 16).to_parquet(exported / "airspace.parquet", index=False)
    stale = publish.stale_rows("cell", root=exported.parent)
    assert len(stale) == 1 and stale[0]["stored"] == "0" * 16
    back = load_kind(exported, "airspace", verbose=False)          # reads as a sweep does
    assert len(back) == 1 and back["cas"].iloc[0] == "nocas"


def test_a_staged_run_restored_on_an_empty_machine_resumes_without_flying(tmp_path,
                                                                          in_process):
    """A sweep exported (with a network its verdict.json says was trained but not yet
    flown), then restored into empty outputs: the network is back in the cache, the cell's
    result file is back with its keys, and the same sweep run there skips the cell."""
    out, fresh = tmp_path / "out", tmp_path / "fresh"
    argv = ["-m", "sim=airspace", "cas=nocas", "sim.duration_s=20", "seed=0",
            "experiment=smoke", "sweep_id=stage/tune"]
    assert in_process("dac.run", [*argv, f"paths.outputs={out}"]).returncode == 0
    nets = out / "artifacts" / "correction"
    nets.mkdir(parents=True)
    for suffix in publish.NETWORK_FILES:
        (nets / f"trained{suffix}").write_text(suffix)
    (out / "multirun" / "stage" / "verdict.json").write_text(json.dumps(
        {"network_keys": ["trained", "not_trained_yet"]}))
    from dac.frontier import write_stage_times

    write_stage_times(out / "multirun" / "stage", {}, ["tune"], [40], {"tune_s": 7.0})
    exported = publish.export("stage", [out / "multirun" / "stage"], out / "artifacts",
                              ["dac.run ..."], root=tmp_path / "results")
    manifest = json.loads((exported / tables.MANIFEST).read_text())
    assert manifest["networks_not_yet_flown"] == ["trained"]
    # a run split over sittings: one row per sitting and stage, the plan left out
    assert tables.stage_times("stage", exported.parent).splitlines()[2].startswith(
        "| 1 | tune | ")
    publish.restore("stage", fresh / "artifacts", root=exported.parent)
    assert (fresh / "artifacts" / "correction" / "trained.pt").exists()
    done = publish.restore_runs("stage", fresh / "multirun", root=exported.parent)
    cells = [p for p in done if p.suffix == ".parquet"]
    original = next((out / "multirun" / "stage" / "tune").rglob("airspace.parquet"))
    # the run's records come back beside its sweeps, so the next sitting's stage times are
    # added to the first's instead of replacing them
    assert sorted(p.name for p in done if p.suffix == ".json") == ["timings.json",
                                                                    "verdict.json"]
    write_stage_times(fresh / "multirun" / "stage", {}, ["report"], [40],
                          {"report_s": 9.0})
    sittings = json.loads((fresh / "multirun" / "stage" / "timings.json").read_text())[
        "sittings"]
    assert [(x["stages"], x.get("tune_s"), x.get("report_s")) for x in sittings] == \
        [(["tune"], 7.0, None), (["report"], None, 9.0)]
    assert [c.relative_to(fresh / "multirun") for c in cells] == \
        [original.relative_to(out / "multirun")]
    assert results.read_keys(cells[0]) == results.read_keys(original)
    again = in_process("dac.run", [*argv, f"paths.outputs={fresh}"])
    assert again.returncode == 0 and "complete, skipped" in again.stdout, again.stdout[-800:]
    assert pd.read_parquet(cells[0])["nmac_paper"].iloc[0] == \
        pd.read_parquet(original)["nmac_paper"].iloc[0]
    assert publish.restore_runs("stage", fresh / "multirun", root=exported.parent) == []


def test_the_reproduce_plan_lists_every_stage_and_defers_what_needs_an_export(tmp_path,
                                                                              capsys):
    from dac import reproduce

    all_stages = reproduce.stages()
    assert {"paper", "frontier"} <= {s["name"] for s in all_stages}
    total = reproduce.plan(all_stages, tmp_path, ["hydra/launcher=ray"])
    text = capsys.readouterr().out
    assert total == pytest.approx(sum(float(s["estimate_h"]) for s in all_stages))
    assert "python -m dac.study experiment=paper hydra/launcher=ray" in text
    assert "(after the stage whose export it reads)" in text        # {paper.chosen_w_c...}
    (tmp_path / "paper").mkdir()
    (tmp_path / "paper" / tables.MANIFEST).write_text(json.dumps(
        {"wc_selection": {"chosen_w_c": {"corrected_closest": 0.05}}, "code_states": []}))
    cmd = next(c for s in all_stages for c in s["commands"] if "chosen_w_c.corrected_closest"
               in c)
    assert "cas.w_c=0.05" in reproduce.command_argv(cmd, tmp_path, [])


def test_a_committed_corrected_cell_flown_again_with_its_committed_network_gives_its_row(
        tmp_path):
    """The smoke study's first CorrectedClosest airspace row of our mode: its committed
    network restored into an empty cache, the cell composed from the row's own overrides and
    flown in process gives the committed metrics exactly (nothing is trained)."""
    from dac.analysis.results import result_keys
    from dac.core.config import compose
    from dac.correction.policy import flown_train_cfg, network_is_cached
    from dac.sim import run_experiment

    rows = pd.read_parquet(tables.experiment_dir("smoke") / "airspace.parquet")
    row = rows[(rows["cas"] == "corrected_closest") & ~rows["casim_shared_sensor"]].iloc[0]
    publish.restore("smoke", tmp_path / "artifacts")
    tokens = [t for t in row["overrides"].split() if not t.startswith("hydra")]
    cfg = compose([*tokens, f"paths.outputs={tmp_path}",
                   f"paths.artifacts={tmp_path / 'artifacts'}"])
    assert result_keys(cfg)["result_key"] == row["result_key"]
    assert network_is_cached(flown_train_cfg(cfg)), "no committed network of the cell's key"
    again = run_experiment(cfg).iloc[0]
    for col in ("nmac_paper", "nmac_events_per_fh", "route_len_norm", "alert_frac",
                "flights_created", "flights_arrived", "mean_airborne", "locked_pairs"):
        assert again[col] == row[col], col


def test_the_verdict_choices_table_reads_the_rule_off_the_held_out_rows(tmp_path):
    """A verdict export whose tune sweep holds three VICASMulti tables on two held-out seeds
    (and a report row that must not count): within each route budget the lowest-NMAC table
    whose mean route fits is chosen, worked out by hand below; no table fits route 1.05."""
    root = tmp_path / "multirun" / "verdict"
    # w_conflict: (NMAC, route) on seeds 100 and 101
    cells = {15.0: ((8.0, 1.08), (10.0, 1.10)), 250.0: ((3.0, 1.25), (5.0, 1.35)),
             1500.0: ((1.0, 1.6), (1.2, 1.8))}
    for w, per_seed in cells.items():
        for seed, (nmac, route) in zip((100, 101), per_seed, strict=True):
            row = pd.DataFrame([{"cas": "vicas_multi", "rate": 40.0, "seed": seed,
                                 "duration_s": 5000.0, "nmac_paper": nmac,
                                 "route_len_norm": route, "casim_shared_sensor": False}])
            over = f"cas=vicas_multi mdp.reward.w_conflict={w} rate=40 seed={seed}".split()
            results.write_parquet(results.with_config_columns(row, {}, over),
                                  root / "tune" / f"w={w},seed={seed}" / "airspace.parquet")
    report = pd.DataFrame([{"cas": "vicas_multi", "rate": 40.0, "seed": 0, "duration_s": 5000.0,
                            "nmac_paper": 0.001, "route_len_norm": 1.0,
                            "casim_shared_sensor": False}])
    results.write_parquet(results.with_config_columns(
        report, {}, "cas=vicas_multi mdp.reward.w_conflict=15.0 rate=40 seed=0".split()),
        root / "report" / "w=15,seed=0" / "airspace.parquet")
    grids = {"vicas_multi": {"mdp.reward.w_conflict": [15.0, 250.0, 1500.0]}}
    (root / "verdict.json").write_text(json.dumps(
        {"grids": grids, "route_budgets": [1.05, 1.2, 1.5, 2.0], "nmac_budgets": {"40": [5.0]}}))
    art = tmp_path / "artifacts"
    (art / "correction").mkdir(parents=True)
    exported = publish.export("verdict", [root], art, ["dac.frontier ..."],
                              root=tmp_path / "results")
    text = tables.generators(exported.parent)["verdict/verdict_choices"]()
    got = {}
    for line in text.splitlines()[2:]:
        cells_ = [c.strip() for c in line.strip("|").split("|")]
        got[cells_[1]] = (cells_[3], cells_[4], cells_[5], cells_[6])
    # mean routes 1.09, 1.30, 1.70; mean NMAC 9.0, 4.0, 1.1
    assert got["route within 1.05"][0] == "none within the budget"
    assert got["route within 1.2"][:3] == ("w_conflict=15", "9", "1.090")
    assert got["route within 1.5"][:3] == ("w_conflict=250", "4", "1.300")
    assert got["route within 2"][:3] == ("w_conflict=1500", "1.1", "1.700")
    assert got["route within 2"][3] == "2"                       # tune runs only
    # NMAC within 5: the shortest route among 250 (4.0) and 1500 (1.1)
    assert got["NMAC within 5"][:3] == ("w_conflict=250", "4", "1.300")


def _verdict_cell(root, split, cas, knob, seed, nmac, route, rate=40):
    row = pd.DataFrame([{"cas": cas, "rate": float(rate), "seed": seed, "duration_s": 5000.0,
                         "nmac_paper": nmac, "route_len_norm": route,
                         "casim_shared_sensor": False}])
    over = f"cas={cas} {knob} rate={rate} seed={seed}".split()
    results.write_parquet(results.with_config_columns(row, {}, over),
                          root / split / f"{cas},{knob},rate={rate},seed={seed}"
                          / "airspace.parquet")


def test_the_verdict_budget_table_reads_the_held_out_choice_on_the_reported_seeds(tmp_path):
    """Two CAS on two held-out and three reported seeds, worked by hand. Within route 1.5
    VICASMulti's w_conflict 250 (held-out NMAC 4, route 1.3) and MVP's lookahead 20 (6, 1.4)
    are chosen; VICASMulti is the best on the held-out seeds, so MVP's reported NMAC
    (5, 7, 6 on seeds 0-2) is compared with its (2, 3, 4), paired by seed: differences
    3, 4, 2, mean 3, s.e. 1/sqrt(3), t(2): interval 3 ± 4.303/sqrt(3), p 0.035, the only
    comparison, so Holm leaves it. The unchosen settings' reported rows must not count."""
    root = tmp_path / "multirun" / "verdict"
    tune = {("vicas_multi", "mdp.reward.w_conflict=15.0"): ((9.0, 1.1), (9.0, 1.1)),
            ("vicas_multi", "mdp.reward.w_conflict=250.0"): ((3.0, 1.25), (5.0, 1.35)),
            ("mvp", "cas.lookahead_s=10.0"): ((8.0, 1.2), (8.0, 1.2)),
            ("mvp", "cas.lookahead_s=20.0"): ((6.0, 1.4), (6.0, 1.4))}
    for (cas, knob), per_seed in tune.items():
        for seed, (nmac, route) in zip((100, 101), per_seed, strict=True):
            _verdict_cell(root, "tune", cas, knob, seed, nmac, route)
    # a rate tuned but not yet reported stays out of the budget table
    _verdict_cell(root, "tune", "mvp", "cas.lookahead_s=10.0", 100, 1.0, 1.0, rate=20)
    report = {("vicas_multi", "mdp.reward.w_conflict=250.0"): (2.0, 3.0, 4.0),
              ("mvp", "cas.lookahead_s=20.0"): (5.0, 7.0, 6.0),
              ("mvp", "cas.lookahead_s=10.0"): (0.0, 0.0, 0.0)}     # not chosen at 1.5
    for (cas, knob), per_seed in report.items():
        for seed, nmac in enumerate(per_seed):
            _verdict_cell(root, "report", cas, knob, seed, nmac, 1.3)
    grids = {"vicas_multi": {"mdp.reward.w_conflict": [15.0, 250.0]},
             "mvp": {"cas.lookahead_s": [10.0, 20.0]}}
    (root / "verdict.json").write_text(json.dumps(
        {"rates": [40], "grids": grids, "route_budgets": [1.5],
         "nmac_budgets": {"40": [], "20": []},
         "paper_settings": {"mvp": {"cas.lookahead_s": 10.0}}}))
    art = tmp_path / "artifacts"
    (art / "correction").mkdir(parents=True)
    exported = publish.export("verdict", [root], art, ["dac.frontier ..."],
                              root=tmp_path / "results")
    gens = tables.generators(exported.parent)
    table, paper_rows = tables.verdict_table("verdict", exported.parent)
    assert set(table["rate"]) == {40.0}
    mvp = table[table["cas"] == "mvp"].iloc[0]
    assert mvp["knob"] == "lookahead_s=20" and mvp["best"] == "vicas_multi"
    half = 4.302653 / np.sqrt(3)
    assert mvp["diff"] == pytest.approx(3.0)
    assert (mvp["diff_lo"], mvp["diff_hi"]) == pytest.approx((3 - half, 3 + half), rel=1e-5)
    assert mvp["p_holm"] == pytest.approx(0.0351, abs=5e-4)
    lines = gens["verdict/verdict_budget"]().splitlines()
    mvp_line = next(line for line in lines if "| MVP |" in line)
    assert f"NMAC 3 [{3 - half:.3g}, {3 + half:.3g}]" in mvp_line
    assert "VICASMulti lower" in mvp_line
    summary = gens["verdict/verdict_summary"]().splitlines()[2]
    cells = [c.strip() for c in summary.strip("|").split("|")]
    assert cells[2] == "VICASMulti (w_conflict=250)"
    assert cells[3].startswith("NMAC 3 [")                      # mean of 2, 3, 4
    assert (cells[4], cells[5], cells[6]) == ("", "MVP", "")
    # at a glance: MVP significantly worse, the only other CAS read there, hence the star
    assert gens["verdict/verdict_overview"]().splitlines()[2] == "| 40 | VICASMulti * |"
    # the paper's setting (lookahead 10) read on the reported seeds: NMAC 0 on each
    assert paper_rows.iloc[0]["nmac_paper"] == 0.0
    assert "| 40 | MVP | lookahead_s=10 | 0 [0, 0] |" in gens["verdict/verdict_paper_settings"]()
    # the budget figure plots exactly these: each chosen setting's reported mean at its budget
    from dac.analysis import figures

    fig, points = figures.verdict_budget("verdict", exported.parent)
    chosen = points[points["kind"] == "chosen"].set_index("cas")
    assert chosen.loc["vicas_multi", "nmac_paper"] == pytest.approx(3.0)
    assert chosen.loc["mvp", "nmac_paper"] == pytest.approx(6.0)
    assert (chosen["budget"] == 1.5).all()
    assert points[points["kind"] == "paper setting"]["nmac_paper"].tolist() == [0.0]
