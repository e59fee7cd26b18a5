"""The study's commands: configs compose, every CAS flies, sweeps, races, resume, bad input."""

from __future__ import annotations

import subprocess
import sys

import pytest

from dac.analysis.results import load_results
from dac.cli.checks import check_overrides
from dac.core.config import ConfigError, compose, group_options, in_all_options

GROUPS = ("mdp", "cas", "sim", "correction", "experiment")
TINY = ["experiment=smoke", "sim.duration_s=60", "sim.n_initial=10"]


def run_cli(args, **kw):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, **kw)


@pytest.mark.parametrize("group", GROUPS)
def test_every_option_composes(group):
    options = group_options(group)
    assert options, f"conf/{group} is empty"
    for option in options:
        cfg = compose([f"{group}={option}"])
        assert cfg.rate > 0 and "mdp" in cfg and "sim" in cfg


def test_cas_all_multirun_one_parquet_per_cell_and_resume(tmp_path, in_process, small_outputs,
                                                          small_table):
    """Every CAS flies a smoke cell at two rates (this sweep is also what was
    `test_every_cas_flies_a_smoke_cell`, one `run_experiment` per CAS). In process under the
    basic launcher (the launchers have their own test below), on the session's small table
    (the corrected CAS train their smoke networks once per session)."""
    out = tmp_path / "outputs"
    args = ["-m", "cas=all", "rate=5,60", *TINY, f"paths.outputs={out}",
            f"paths.artifacts={small_outputs / 'artifacts'}", "sweep_id=t",
            "hydra/launcher=basic"]
    res = in_process("dac.run", args)
    assert res.returncode == 0, res.stderr[-2000:]
    files = sorted((out / "multirun" / "t").rglob("*.parquet"))
    n_cas = len(in_all_options("cas"))     # every option but those marked cas.in_all: false
    assert len(files) == 2 * n_cas
    df = load_results(out / "multirun" / "t")
    assert len(df) == 2 * n_cas
    assert set(df.cas) == {compose([f"cas={c}"]).cas.name for c in in_all_options("cas")}
    assert sorted(set(df.rate)) == [5, 60]
    for col in ("nmac_paper", "route_len_norm", "enc_1", "enc_6plus", "choice_cas"):
        assert col in df
    assert df.groupby(["choice_cas", "rate"]).size().eq(1).all()   # one row per cell
    assert (df.flights_created > 0).all() and (df.nmac_paper >= 0).all()
    assert (df.loc[df.choice_cas == "nocas", "alert_frac"] == 0.0).all()
    # interrupt: lose one cell, then rerun the same sweep: only that cell is redone
    lost = files[0]
    kept = {p: p.stat().st_mtime_ns for p in files[1:]}
    lost.unlink()
    res = in_process("dac.run", args)
    assert res.returncode == 0, res.stderr[-2000:]
    assert lost.exists()
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())
    assert res.stdout.count("skipped") == len(kept)


# slow: the lock is covered fast by test_artifacts::test_concurrent_callers_build_once (threads),
# test_reward::test_parallel_joblib_jobs_build_a_shared_table_once (processes) and
# test_reward::test_grid_runs_on_the_small_table_shares_tables_and_resumes (real tables, once each)
@pytest.mark.slow
def test_racing_jobs_build_the_table_once(tmp_path):
    code = ("import json; from dac.table.vi import load_table; "
            f"t = load_table(['mdp=small', 'paths.outputs={tmp_path}'], progress=False); "
            "print(json.dumps(t.meta['cached']))")
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
             for _ in range(3)]
    flags = [p.communicate()[0].strip().splitlines()[-1] for p in procs]
    assert sorted(flags) == ["false", "true", "true"]
    assert len(list((tmp_path / "artifacts" / "qtable").glob("*.npz"))) == 1


@pytest.mark.parametrize("bad, key", [("cas=bogus", "cas"), ("rate=-5", "rate"),
                                      ("rate=abc", "rate"), ("rate=5,-1", "rate"),
                                      ("sim=nope", "sim")])
def test_bad_overrides_fail_before_any_job(bad, key, tmp_path, in_process):
    with pytest.raises(ConfigError, match=key):
        check_overrides([bad])
    res = in_process("dac.run", ["-m", bad, "rate=5" if key != "rate" else "seed=0",
                                 f"paths.outputs={tmp_path}", "sweep_id=bad"])
    assert res.returncode != 0
    assert f"{key}" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "multirun").exists()


@pytest.mark.parametrize("bad, message", [
    ("mdp.reward.w_rho=interval(-5, 10)", "mdp.reward.w_rho"),  # lower end out of range
    ("mdp.solver.discount=interval(0.5, 1.0)", "mdp.solver.discount"),  # upper end
    ("mdp.grid.rho.n=interval(5.5, 9)", "mdp.grid.rho.n"),  # a float end for an integer
    ("mdp.reward.w_rho=interval(10, 5)", "lo < hi")])
def test_a_sampled_range_is_checked_at_both_ends(bad, message):
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        check_overrides([bad, "mdp=small"])
    check_overrides(["mdp.reward.w_rho=interval(100, 2500)", "mdp=small"])


def test_unknown_cas_lists_valid_ones():
    with pytest.raises(ConfigError) as err:
        check_overrides(["cas=bogus"])
    for option in group_options("cas"):
        assert option in str(err.value)


def test_study_commands_cover_every_stage():
    from dac.study import stage_commands

    commands = stage_commands(["experiment=smoke"])
    assert list(commands) == ["solve", "train", "select_wc", "sweep", "figures"]
    sweeps = [" ".join(c) for c in commands["sweep"]]
    for sim in ("airspace", "stress", "alerts", "slices", "trajectories"):
        assert any(f"sim={sim}" in s for s in sweeps)
    assert all("experiment=smoke" in s for s in sweeps)
    assert len(commands["train"]) == 2


# None: the default (joblib, one job per core). An explicit joblib is slow here and covered
# by the default case and by test_entry's SIGTERM test (a joblib sweep and its rerun)
@pytest.mark.parametrize("launcher", [None, "basic",
                                      pytest.param("joblib", marks=pytest.mark.slow),
                                      "submitit_local"])
def test_sweep_runs_under_hydra_launchers(launcher, tmp_path, in_process):
    # the cluster launchers run the same jobs; submitit's local executor stands in for SLURM;
    # None: the default launcher (joblib, one job per core), as Hydra recorded it
    from omegaconf import OmegaConf

    pick = [] if launcher is None else [f"hydra/launcher={launcher}"]
    # the launching process is this one; the launcher's workers or jobs are real processes
    res = in_process("dac.run", ["-m", "cas=nocas,vicas_closest", "rate=5", *TINY, *pick,
                                 f"paths.outputs={tmp_path}", "sweep_id=l"])
    assert res.returncode == 0, res.stderr[-2000:]
    df = load_results(tmp_path / "multirun" / "l")
    assert sorted(df.cas) == ["nocas", "vicas_closest"]
    used = OmegaConf.load(tmp_path / "multirun" / "l" / "multirun.yaml").hydra.launcher
    expected = {None: "JoblibLauncher", "basic": "BasicLauncher", "joblib": "JoblibLauncher",
                "submitit_local": "LocalLauncher"}[launcher]
    assert used._target_.endswith(expected)
    if launcher is None:
        assert used.n_jobs == -1  # every core
    # the jobs' compiled steps: one thread each beside other jobs, the basic launcher's null
    from dac.analysis.results import parquet_files, read_config

    threads = {read_config(p).sim.threads for p in parquet_files(tmp_path / "multirun" / "l")}
    assert threads == ({None} if launcher == "basic" else {1})


@pytest.mark.slow
def test_glob_sweeps_every_cas(tmp_path):
    # Hydra's own glob over the cas group sweeps every option (cas=all leaves out those marked
    # cas.in_all: false)
    res = run_cli(["dac.run", "-m", "cas=glob(*)", "rate=20", *TINY,
                   f"paths.outputs={tmp_path}", "sweep_id=g"])
    assert res.returncode == 0, res.stderr[-2000:]
    df = load_results(tmp_path / "multirun" / "g")
    assert sorted(df.choice_cas) == group_options("cas")


def test_study_starts_no_solve_or_train_whose_artifact_is_cached(tmp_path, small_outputs,
                                                                 small_table, capsys):
    """A solve or a training whose artifact is cached and valid (the check the command makes
    itself) is not started; a missing, incomplete or damaged one is."""
    import shutil

    import torch

    from dac.correction.network import CorrectionNet, save_network
    from dac.correction.policy import network_path
    from dac.study import all_done, run_stage

    solve = [sys.executable, "-m", "dac.solve", "mdp=small", f"paths.outputs={small_outputs}"]
    assert all_done(solve) == "its artifact is cached"
    run_stage("solve", [solve], 1)
    assert "its artifact is cached: not started" in capsys.readouterr().out
    fresh = [*solve[:-1], f"paths.outputs={tmp_path / 'fresh'}"]
    assert all_done(fresh) == ""                               # not solved there
    shutil.copytree(small_outputs / "artifacts", tmp_path / "fresh" / "artifacts")
    assert all_done(fresh) == "its artifact is cached"
    table = next((tmp_path / "fresh" / "artifacts").rglob("*.npz"))
    table.write_bytes(table.read_bytes()[:1000])                # damaged: solved again
    assert all_done(fresh) == ""
    assert all_done([*solve, "mdp.reward.w_conflict=7.0"]) == ""   # another table
    assert all_done([*solve, "mdp.grid.rho.n=-1"]) == ""         # invalid: the command says so

    train = [sys.executable, "-m", "dac.train", "experiment=correction_smoke",
             f"paths.outputs={small_outputs}", "seed=17"]
    cfg = compose(train[3:])
    path = network_path(cfg)
    path.parent.mkdir(parents=True, exist_ok=True)
    assert all_done(train) == ""
    net = CorrectionNet()
    save_network(net, path, {"complete": False})
    assert all_done(train) == ""                                # an unfinished network
    save_network(net, path, {"complete": True})
    assert all_done(train) == "its artifact is cached"
    assert all_done([*train[:-1], "seed=18"]) == ""             # another network
    with torch.no_grad():
        next(net.parameters())[0, 0] = float("nan")
    save_network(net, path, {"complete": True})
    assert all_done(train) == ""                                # a diverged one
    path.unlink()


def test_study_starts_no_sweep_command_whose_cells_are_all_done(tmp_path, capsys, in_process):
    """`dac.study.all_done` counts a sweep command's cells as its own launching process
    would (same expansion, same done check): all done -> the command is not started."""
    from dac.study import all_done, run_stage

    out = tmp_path / "outputs"
    sweep = ["sim=airspace", "cas=nocas", "seed=0,1", *TINY, f"paths.outputs={out}",
             "sweep_id=s"]
    cmd = [sys.executable, "-m", "dac.run", "--multirun", *sweep]
    assert all_done(cmd) == ""                    # nothing run yet
    # in process, under the basic launcher (no part of a cell); the stage below is a real one
    res = in_process("dac.run", [*cmd[3:], "hydra/launcher=basic"])
    capsys.readouterr()
    assert res.returncode == 0, res.stderr[-2000:]
    files = sorted((out / "multirun" / "s").rglob("airspace.parquet"))
    assert len(files) == 2
    assert all_done(cmd) == "all 2 cells complete"
    more = [sys.executable, "-m", "dac.run", "--multirun",
            *[("seed=0,1,2" if o == "seed=0,1" else o) for o in sweep]]
    assert all_done(more) == ""                   # a new seed: one cell to run
    assert all_done([*cmd, "sim.dt=0.5"]) == ""   # another result (another folder)
    stamps = [p.stat().st_mtime_ns for p in files]
    run_stage("sweep", [cmd], 1)
    assert "all 2 cells complete: not started" in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in files] == stamps
    files[0].unlink()
    assert all_done(cmd) == ""                    # a lost cell: the command runs again
    run_stage("sweep", [cmd], 1)
    assert files[0].exists() and files[1].stat().st_mtime_ns == stamps[1]


def test_a_changed_w_c_choice_sets_the_earlier_choice_cells_aside(tmp_path, capsys):
    """After a selection that changed (retrained networks), the reported sweeps' corrected
    cells flown at another w_c leave the study's folder for `<name>.superseded/`, so the
    report reads one row per CAS; cells at the chosen weight, table CAS cells and the casim
    mode's `training` cells stay where they are."""
    import pandas as pd

    from dac.analysis.results import write_parquet
    from dac.study import set_aside_superseded

    cfg = compose(["experiment=paper", f"paths.outputs={tmp_path}"])
    root = tmp_path / "multirun" / "paper"
    cells = {"airspace/old": ["cas=corrected_closest", "cas.w_c=0.02"],
             "airspace/chosen": ["cas=corrected_closest", "cas.w_c=0.05"],
             "airspace/table": ["cas=vicas_multi"],
             "airspace_casim/training": ["cas=corrected_closest", "cas.w_c=training"],
             "stress/old_sector": ["cas=corrected_sector", "cas.w_c=0.05"]}
    for cell, over in cells.items():
        write_parquet(pd.DataFrame({"x": [1.0]}), root / cell / "airspace.parquet",
                      compose(over))
    moved = set_aside_superseded(cfg, {"corrected_closest": 0.05, "corrected_sector": 0.02})
    aside = tmp_path / "multirun" / "paper.superseded"
    assert sorted(moved) == [aside / "airspace" / "old", aside / "stress" / "old_sector"]
    assert all((p / "airspace.parquet").exists() for p in moved)
    left = sorted(str(p.parent.relative_to(root)) for p in root.rglob("*.parquet"))
    assert left == ["airspace/chosen", "airspace/table", "airspace_casim/training"]
    assert "2 cell(s) flown at an earlier choice" in capsys.readouterr().out
    assert set_aside_superseded(cfg, {"corrected_closest": 0.05,
                                      "corrected_sector": 0.02}) == []    # nothing left


def test_a_nested_study_name_sets_its_cells_aside_beside_its_own_folder(tmp_path):
    """The frontier's tuned-table study is named `frontier/tuned_table`: its superseded cells
    go to `frontier/tuned_table.superseded/`, beside its folder and inside the frontier's."""
    import pandas as pd

    from dac.analysis.results import write_parquet
    from dac.study import set_aside_superseded

    cfg = compose(["experiment=paper", f"paths.outputs={tmp_path}",
                   "study.name=frontier/tuned_table"])
    root = tmp_path / "multirun" / "frontier" / "tuned_table"
    write_parquet(pd.DataFrame({"x": [1.0]}), root / "airspace" / "old" / "airspace.parquet",
                  compose(["cas=corrected_closest", "cas.w_c=0.05"]))
    moved = set_aside_superseded(cfg, {"corrected_closest": 0.02})
    assert moved == [tmp_path / "multirun" / "frontier" / "tuned_table.superseded"
                     / "airspace" / "old"]
    assert (moved[0] / "airspace.parquet").exists()
