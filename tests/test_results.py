"""The one results layer and the one source of paths, driven as a user would: a truncated
parquet, an empty or missing folder, runs of different durations, a repeated run,
DAC_OUTPUTS honoured from any folder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dac.analysis import results
from dac.analysis import summary as analysis
from dac.sim.metrics import ENCOUNTER_BINS

ROOT = Path(__file__).resolve().parent.parent


def py(code, outputs=None, cwd=ROOT, **env):
    e = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", **env)
    if outputs is not None:
        e["DAC_OUTPUTS"] = str(outputs)
    return subprocess.run([sys.executable, *code], cwd=cwd, env=e, capture_output=True,
                          text=True, timeout=600)


def airspace_row(cas, rate, seed, duration, nmac, enc):
    return dict(cas=cas, rate=float(rate), seed=seed, duration_s=float(duration),
                nmac_paper=nmac, nmac_events_per_fh=nmac, route_len_norm=1.0, alert_frac=0.0,
                mean_airborne=10.0, flights_arrived=1, **dict(zip(ENCOUNTER_BINS, enc,
                                                                   strict=True)))


def write(root, name, rows, overrides=""):
    df = pd.DataFrame(rows).assign(overrides=overrides, choice_sim="airspace")
    return results.write_parquet(df, Path(root) / name / "airspace.parquet")


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    """Two real No CAS cells from the `dac.run -m` command (in process)."""
    from conftest import run_command

    out = tmp_path_factory.mktemp("outputs")
    res = run_command("dac.run", ["-m", "cas=nocas", "seed=0,1", "sim.duration_s=20",
                                  "sim.n_initial=5", "sweep_id=t", "hydra/launcher=basic"], out)
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.xdist_group("results_sweep")  # one worker runs the module fixture's sweep
def test_truncated_parquet_is_reported_and_fails_by_default(sweep_dir, tmp_path, capsys,
                                                            in_process):
    import shutil

    root = tmp_path / "multirun"
    shutil.copytree(sweep_dir / "multirun" / "t", root / "t")
    files = sorted(root.rglob("*.parquet"))
    bad = files[0]
    bad.write_bytes(bad.read_bytes()[: bad.stat().st_size // 2])
    # the library: raises naming the file; strict=False skips it with a warning
    capsys.readouterr()
    with pytest.raises(results.ResultsError) as err:
        results.load_results(root)
    assert "1 unreadable result file(s)" in str(err.value) and str(bad) in str(err.value)
    df = results.load_results(root, strict=False)
    assert len(df) == 1
    printed = capsys.readouterr().err
    assert f"[error] cannot read {bad}" in printed and f"[warn] cannot read {bad}" in printed
    # the report: names the file, exit 2, no notebook run, no traceback
    rep = in_process("dac.report", ["--results", str(root), "--figures", str(tmp_path / "f"),
                                    "--inprocess", "--only", "airspace"])
    assert rep.returncode == 2, rep.stdout + rep.stderr
    assert str(bad) in rep.stderr and "Traceback" not in rep.stderr
    assert not (tmp_path / "f").exists()
    # the sweep, run again: the damaged cell is redone, the other skipped
    again = in_process("dac.run", ["-m", "cas=nocas", "seed=0,1", "sim.duration_s=20",
                                   "sim.n_initial=5", "sweep_id=t"], tmp_path)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("complete, skipped") == 1 and f"{bad}: unreadable" in again.stderr
    assert len(results.load_results(root)) == 2


@pytest.mark.parametrize("make", ["missing", "empty", "no_parquet"])
def test_empty_or_missing_folder_is_an_error_naming_it(tmp_path, make, in_process):
    folder = tmp_path / "res"
    if make != "missing":
        folder.mkdir()
    if make == "no_parquet":
        (folder / "notes.txt").write_text("x")
    with pytest.raises(results.ResultsError, match=str(folder)):
        results.load_results(folder)
    with pytest.raises(results.ResultsError, match=str(folder)):
        analysis.load_kind(folder, "airspace")
    rep = in_process("dac.report", ["--results", str(folder), "--figures",
                                    str(tmp_path / "f"), "--inprocess"])
    assert rep.returncode == 2 and str(folder) in rep.stderr and "Traceback" not in rep.stderr


def test_a_notebook_fails_on_an_empty_folder(tmp_path):
    from dac import report

    (tmp_path / "res").mkdir()
    r = report.execute_inprocess(report.NOTEBOOKS / "01_airspace.py", tmp_path / "res",
                                 tmp_path / "fig")
    assert not r["ok"] and "ResultsError" in r["error"] and str(tmp_path / "res") in r["error"]


def test_airspace_table_keeps_durations_apart_and_counts_a_repeat_once(tmp_path):
    ref = [0.5, 0.2, 0.1, 0.1, 0.05, 0.05]
    alt = [0.4, 0.2, 0.1, 0.1, 0.1, 0.1]
    for seed in (0, 1):
        write(tmp_path, f"short_nocas_{seed}", [airspace_row("nocas", 5, seed, 300, 1.0, ref)])
        write(tmp_path, f"short_vicas_{seed}",
              [airspace_row("vicas_multi", 5, seed, 300, 2.0 + seed, alt)])
    write(tmp_path, "long_nocas", [airspace_row("nocas", 5, 0, 5000, 10.0, ref)])
    write(tmp_path, "long_vicas", [airspace_row("vicas_multi", 5, 0, 5000, 20.0, ref)])
    # the short seed-0 cell run again (a second sweep with the same settings)
    write(tmp_path, "repeat_vicas_0", [airspace_row("vicas_multi", 5, 0, 300, 2.0, alt)])
    # the notebooks' loader drops the repeat (7 files, 6 distinct cells)
    rows = analysis.load_kind(tmp_path, "airspace", verbose=False)
    assert len(rows) == 6
    table = analysis.airspace_summary(analysis.add_d_tv(rows))
    v = table[table["cas"] == "vicas_multi"].set_index("label")
    assert len(v) == 2  # one row per duration, never averaged together
    short = v.loc["VICASMulti [duration_s=300]"]
    long = v.loc["VICASMulti [duration_s=5000]"]
    assert short["seeds"] == 2 and long["seeds"] == 1
    # the repeat does not count as a seed: mean of seeds 0 (2.0) and 1 (3.0), se of two
    assert short["nmac_paper"] == pytest.approx(2.5)
    assert short["nmac_paper_se"] == pytest.approx(np.std([2.0, 3.0], ddof=1) / np.sqrt(2))
    assert long["nmac_paper"] == pytest.approx(20.0)
    # one D_TV: against No CAS at the same rate, duration and seed (0.1 short, 0 long)
    assert short["d_tv"] == pytest.approx(0.1) and long["d_tv"] == pytest.approx(0.0)


def test_paths_resolve_against_the_project_not_the_current_folder(tmp_path):
    code = ["-c", "from dac.core.config import paths; import json; "
                  "print(json.dumps({k: str(v) for k, v in paths().items()}))"]
    here = py(code, cwd=ROOT / "notebooks")
    assert here.returncode == 0, here.stderr
    import json

    p = json.loads(here.stdout.strip().splitlines()[-1])
    outputs = Path(os.environ["DAC_OUTPUTS"]) if "DAC_OUTPUTS" in os.environ else ROOT / "outputs"
    assert p["outputs"] == os.path.normpath(str(outputs if outputs.is_absolute()
                                                else ROOT / outputs))
    assert p["multirun"] == p["outputs"] + "/multirun" and p["figures"] == p["outputs"] + "/figures"
    rel = py(code, cwd=tmp_path, DAC_OUTPUTS="p3/")
    assert json.loads(rel.stdout.strip().splitlines()[-1])["artifacts"] == \
        str(ROOT / "p3" / "artifacts")


@pytest.mark.xdist_group("results_sweep")  # one worker runs the module fixture's sweep
def test_report_and_load_table_honour_dac_outputs_from_notebooks_folder(
        sweep_dir, tmp_path, in_process, small_outputs, small_table):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(sweep_dir / "multirun", out / "multirun")
    # the session's small table copied in: found there (its path is the check), not solved
    shutil.copytree(small_outputs / "artifacts" / "qtable", out / "artifacts" / "qtable")
    rep = in_process("dac.report", ["--inprocess", "--only", "airspace"], out,
                     cwd=ROOT / "notebooks", MPLBACKEND="Agg")
    assert rep.returncode == 0, rep.stdout + rep.stderr
    assert (out / "figures" / "performance.md").exists()
    from dac.table.vi import load_table

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DAC_OUTPUTS", str(out))
        mp.chdir(ROOT / "notebooks")
        table = load_table(["mdp=small"], progress=False)
    assert str(table.meta["path"]).startswith(str(out / "artifacts" / "qtable"))
    assert not (ROOT / "notebooks" / "outputs").exists()


def test_q_dtype_at_its_default_leaves_every_result_key_as_before_the_key():
    """Results made before `cas.q_dtype` existed keep their keys at its default (float64);
    float32 flies a different table storage, so it is part of the key."""
    from omegaconf import open_dict

    from dac.core.config import compose

    for cas in ("vicas_multi", "vicas_closest", "vicas_sum"):
        cfg = compose([f"cas={cas}", "rate=60"])
        keys = results.result_keys(cfg)
        before = cfg.copy()
        with open_dict(before):
            del before.cas["q_dtype"]
        assert results.result_keys(before) == keys
        f32 = results.result_keys(compose([f"cas={cas}", "rate=60", "cas.q_dtype=float32"]))
        assert f32["result_key"] != keys["result_key"]
        assert f32["table_key"] == keys["table_key"]


def test_joint_chooser_leaves_every_corrected_result_key_as_before_the_key():
    """Results (and networks) made before `correction.dqn.chooser` existed keep their keys
    with the joint chooser (the key leaves `joint` out): the legacy networks' cells resume as
    complete. `separate`, the default, trains other networks, so it changes both keys."""
    from omegaconf import open_dict

    from dac.core.config import compose
    from dac.correction.policy import _DQN_KEY_DEFAULTS

    assert results.DEFAULT_FREE_KEYS["correction.dqn.chooser"] == _DQN_KEY_DEFAULTS["chooser"]
    for cas in ("corrected_closest", "corrected_sector"):
        cfg = compose([f"cas={cas}", "rate=40", "correction.dqn.chooser=joint"])
        keys = results.result_keys(cfg)
        before = cfg.copy()
        with open_dict(before):
            del before.correction.dqn["chooser"]
        assert results.result_keys(before) == keys
        other = results.result_keys(compose([f"cas={cas}", "rate=40"]))
        assert other["result_key"] != keys["result_key"]
        assert other["network_key"] != keys["network_key"]


def _leaf_keys(node, prefix=""):
    for k, v in node.items():
        if isinstance(v, dict) and v:
            yield from _leaf_keys(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}"


def test_folder_names_leave_out_exactly_the_non_result_keys():
    """conf/config.yaml's override_dirname.exclude_keys (Hydra reads it as a list, it cannot
    derive from code) against dac.core.config.NON_RESULT_KEYS: every excluded key changes no
    result (but `experiment`, whose sweep has its own folder), and every non-result key a
    command line can override is excluded (so overriding it never moves a cell's folder)."""
    from omegaconf import OmegaConf

    from dac.core.config import CONF_DIR, NON_RESULT_KEYS, compose, is_non_result

    root = OmegaConf.load(CONF_DIR / "config.yaml")
    excluded = set(root.hydra.job.config.override_dirname.exclude_keys)
    assert {k for k in excluded if not is_non_result(k)} == {"experiment"}
    overridable = set()
    for over in ([], ["cas=corrected_closest"], ["experiment=paper"]):
        cfg = OmegaConf.to_container(compose(over))
        overridable |= {k for k in _leaf_keys(cfg) if is_non_result(k)}
    assert overridable, NON_RESULT_KEYS
    assert sorted(overridable - excluded) == []
