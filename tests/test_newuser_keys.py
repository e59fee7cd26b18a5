"""Issue 34, items 1, 2 and 5: numerically equal values share one config and one key (table,
network, result, multirun folder, report variant); an unknown key gets the nearest keys and
`+key` cannot add an unread key under the result groups; a refused run leaves no folder, and
`dac.solve` writes under its own folder name."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from dac.analysis.results import result_keys
from dac.cli import entry
from dac.cli.checks import check_overrides
from dac.core.config import ConfigError, canonical_number, compose
from dac.correction.policy import network_key
from dac.table.vi import table_key

ROOT = Path(__file__).resolve().parent.parent


def cli(module, args, outputs, timeout=None):
    """The command in process (`conftest.run_command`)."""
    from conftest import run_command

    return run_command(module, args, outputs)


def all_keys(overrides):
    """Every key a cell has: the table's, the network's, the result's (a corrected CAS flies
    both artifacts), and the keys of a table CAS's result."""
    from omegaconf import OmegaConf

    corrected = compose(["cas=corrected_closest", *overrides])
    table_cas = compose(["cas=vicas_multi", *overrides])
    return {"table": table_key(OmegaConf.to_container(table_cas.mdp, resolve=True)),
            "network": network_key(corrected),
            "corrected": result_keys(corrected), "vicas": result_keys(table_cas)}


# ---------------------------------------------------------------- 1. equal numbers -------

def test_an_integer_typed_for_the_papers_weight_is_the_papers_config():
    """`mdp.reward.w_conflict=50` (the paper's weight, conf/mdp/mid3.yaml's `50.0`) is the
    default config, key for key; `=50.0` too."""
    default = all_keys([])
    assert all_keys(["mdp.reward.w_conflict=50"]) == default
    assert all_keys(["mdp.reward.w_conflict=50.0"]) == default
    # and the correction's reward, which interpolates it, reads the float
    cfg = compose(["mdp.reward.w_conflict=50"])
    assert type(cfg.mdp.reward.w_conflict) is float
    assert type(cfg.correction.reward.w_conflict) is float


def test_equal_values_share_every_key_and_different_ones_do_not():
    a, b = all_keys(["mdp.reward.w_conflict=250"]), all_keys(["mdp.reward.w_conflict=250.0"])
    assert a == b
    other = all_keys(["mdp.reward.w_conflict=251"])
    for k in ("table", "network"):
        assert other[k] != a[k]
    assert other["corrected"]["result_key"] != a["corrected"]["result_key"]
    # an integer key: `seed=3.0` is seed 3 (not refused, not a second key)
    assert result_keys(compose(["seed=3.0"])) == result_keys(compose(["seed=3"]))
    assert type(compose(["seed=3.0"]).seed) is int
    # in a list: the advisories' turn rates typed as integers
    ints = compose(["cas=nocas", "mdp.turn_rates_deg_s=[-10,-5,0,5,10]"])
    assert result_keys(ints) == result_keys(compose(["cas=nocas"]))
    assert list(ints.mdp.turn_rates_deg_s) == [-10.0, -5.0, 0.0, 5.0, 10.0]


def test_canonical_number_by_hand():
    assert type(canonical_number(50, 50.0)) is float                 # a float key
    assert type(canonical_number(3.0, 0)) is int                     # an integer key
    assert canonical_number(2.5, 0) == 2.5                           # refused later, as typed
    assert type(canonical_number(4.0, None)) is int                  # nothing to compare with
    assert canonical_number(True, 1.0) is True                       # booleans stay booleans
    assert canonical_number(1, True) == 1 and type(canonical_number(1, True)) is int
    assert canonical_number({"a": [1, 2.0], "b": 3}, {"a": [0.5, 0], "b": 1.0}) == \
        {"a": [1.0, 2], "b": 3.0}
    assert [type(x) for x in canonical_number([1, 2.0], None)] == [int, int]


def test_equal_values_name_one_multirun_folder():
    """The sweeper's launch-side check and the job find the same folder for `=50`, `=50.0`
    (the folder name is the override as applied: one spelling)."""
    from hydra_plugins.dac_sweeper.sweeper import _sweep_configs, sweep_cells

    argv = ["sim=airspace", "cas=vicas_multi", "mdp.reward.w_conflict=50,50.0,250,250.0",
            "sweep_id=t/eq"]
    loader, config, cells = sweep_cells(argv)
    fast = [c for _, c in _sweep_configs(loader, config, cells)]
    full = [loader.load_sweep_config(config, list(cell)) for cell in cells]
    dirs = [c.hydra.job.override_dirname for c in full]
    name = "cas=vicas_multi,mdp.reward.w_conflict={},sim=airspace"
    assert dirs == [name.format("50.0")] * 2 + [name.format("250.0")] * 2
    assert [c.hydra.job.override_dirname for c in fast] == dirs
    assert [list(c.hydra.overrides.task) for c in fast] == \
        [list(c.hydra.overrides.task) for c in full]


def test_the_report_shows_equal_values_as_one_variant():
    """Results written before the overrides had one spelling: `=50` and `=50.0` rows are one
    variant of the study, `=250` another."""
    from dac.analysis.summary import add_labels

    df = pd.DataFrame({"cas": ["vicas_multi"] * 3,
                       "overrides": ["mdp.reward.w_conflict=50 seed=0",
                                     "mdp.reward.w_conflict=50.0 seed=1",
                                     "mdp.reward.w_conflict=250 seed=0"]})
    out = add_labels(df, verbose=False)
    assert out["variant"].nunique() == 2
    assert out["variant"].iloc[0] == out["variant"].iloc[1] != out["variant"].iloc[2]


def test_fifty_and_fifty_point_zero_fly_one_table_and_one_result(tmp_path):
    """The issue's case, driven as a user would: the second sweep finds the first's result
    complete and solves no second table."""
    base = ["-m", "sim=airspace", "cas=vicas_multi", "mdp=small", "rate=20", "seed=1",
            "sim.duration_s=20", "sim.n_initial=10", "sweep_id=eq", "hydra/launcher=basic"]
    first = cli("dac.run", base + ["mdp.reward.w_conflict=50"], tmp_path)
    assert first.returncode == 0, first.stderr[-2000:]
    again = cli("dac.run", base + ["mdp.reward.w_conflict=50.0"], tmp_path)
    assert again.returncode == 0, again.stderr[-2000:]
    assert "complete, skipped" in again.stdout, again.stdout
    assert len(list((tmp_path / "artifacts" / "qtable").glob("*.npz"))) == 1
    results = [p for p in (tmp_path / "multirun" / "eq").rglob("*.parquet")]
    assert len(results) == 1, results
    stored = json.loads((next((tmp_path / "artifacts" / "qtable").glob("*.npz.json"))
                         ).read_text())
    assert stored["reward"]["w_conflict"] == 50.0 and \
        isinstance(stored["reward"]["w_conflict"], float)


# ---------------------------------------------------------------- 2. unknown keys --------

def guard_error(capsys, overrides) -> str:
    with pytest.raises(SystemExit) as exit_:
        entry.guard(list(overrides))
    assert exit_.value.code == entry.EXIT_BAD_INPUT
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def test_a_misspelled_key_names_the_key_that_exists(capsys):
    line = guard_error(capsys, ["mdp.reward.w_confict=3"])
    assert line.startswith("error: mdp.reward.w_confict=3: no such key")
    assert "did you mean mdp.reward.w_conflict" in line
    assert "+mdp.reward.w_confict" not in line      # no hint to add it
    # a typo in a parent key
    line = guard_error(capsys, ["sim.steerin.snap_deg=5"])
    assert "did you mean sim.steering.snap_deg" in line


@pytest.mark.parametrize("added, near", [
    ("+mdp.reward.w_confict=3", "mdp.reward.w_conflict"),
    ("++sim.durration_s=30", "sim.duration_s"),
    ("+cas.lookahed_s=20", "cas.lookahead_s"),
    ("+correction.dqn.lrr=0.1", "correction.dqn.lr"),
])
def test_an_unread_key_cannot_be_added_under_a_result_group(capsys, added, near):
    overrides = ["cas=mvp", added] if "cas." in added else [added]
    line = guard_error(capsys, overrides)
    key = added.lstrip("+").split("=")[0]
    assert line.startswith(f"error: {added}: no key {key}"), line
    assert f"did you mean {near}" in line, line
    assert "result key" in line


def test_keys_that_exist_and_other_groups_may_still_be_given():
    check_overrides(["mdp.reward.w_conflict=3", "++sim.duration_s=30"], False)
    with pytest.raises(ConfigError, match="no such key"):
        check_overrides(["mdp.reward.nope=3"], False)


# ---------------------------------------------------------------- 5. no folders left -----

def test_unfinished_files_lists_only_what_hydra_wrote(tmp_path):
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        (run / ".hydra" / name).write_text("x")
    (run / "run.log").write_text("")
    (run / ".airspace.parquet.lock").write_text("")
    assert len(entry.unfinished_files(run, "run", ".hydra")) == 6
    (run / "airspace.parquet").write_text("a result")
    assert entry.unfinished_files(run, "run", ".hydra") is None
    (run / "airspace.parquet").unlink()
    (run / ".hydra" / "notes.txt").write_text("the user's")
    assert entry.unfinished_files(run, "run", ".hydra") is None


def test_a_refused_run_leaves_no_folder_and_solve_names_its_own(tmp_path, small_outputs,
                                                                small_table):
    """A run refused for a missing network (exit 2) leaves no folder under runs/; a solve's
    folder is named after the solve (and kept: it succeeded)."""
    art = tmp_path / "art"
    art.mkdir()
    (art / "qtable").symlink_to(small_outputs / "artifacts" / "qtable")   # no network here
    args = ["experiment=smoke", "cas=corrected_closest", "cas.train_if_missing=false",
            "sim=airspace", "sim.duration_s=10", "sim.n_initial=5", "rate=5",
            f"paths.artifacts={art}"]
    out = cli("dac.run", args, tmp_path)
    assert out.returncode == 2 and "build it with" in out.stderr, out.stderr[-2000:]
    runs = tmp_path / "runs"
    assert not runs.exists() or not any(runs.iterdir()), list(runs.rglob("*"))
    solve = cli("dac.solve", ["mdp=small", f"paths.artifacts={art}"], tmp_path)
    assert solve.returncode == 0, solve.stderr[-2000:]
    assert json.loads(solve.stdout.strip().splitlines()[-1])["cached"] is True
    folders = [p.name for p in runs.glob("*/*")]
    assert len(folders) == 1 and "_solve_small_" in folders[0], folders
    assert "airspace" not in folders[0] and "vicas" not in folders[0]
