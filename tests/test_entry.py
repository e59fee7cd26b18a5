"""The entry points as a user types them: bad values (one line naming the key and the allowed
range, exit code 2, no traceback, nothing run), --help, single-run folders that cannot
collide, resume by result key, clean shutdown on SIGTERM."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from dac.analysis import results

ROOT = Path(__file__).resolve().parent.parent
TINY = ["sim.duration_s=20", "sim.n_initial=5", "sim.progress=false"]


def cli(module, args, outputs, timeout=300, **kw):
    env = dict(os.environ, DAC_OUTPUTS=str(outputs), PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", module, *args], cwd=kw.pop("cwd", ROOT),
                          env=env, capture_output=True, text=True, timeout=timeout, **kw)


# the bad values of issue 11, each: (command, overrides, key named, allowed range named)
BAD = [
    ("dac.run", ["seed=-1"], "seed=-1", ">= 0"),
    ("dac.run", ["sim.duration_s=abc"], "sim.duration_s='abc'", "> 0"),
    ("dac.run", ["sim.duration_s="], "sim.duration_s=''", "empty value; expected a"),
    ("dac.run", ["mdp.reward.w_nmac=abc"], "mdp.reward.w_nmac='abc'", ">= 0"),
    ("dac.run", ["rate=inf"], "rate=inf", "finite number > 0"),
    ("dac.run", ["rate=1e9"], "sim.max_airborne", "0 < rate <="),
    ("dac.solve", ["mdp.solver.discount=1.5"], "mdp.solver.discount=1.5", "< 1"),
    ("dac.train", ["correction.dqn.total_steps=-5"], "correction.dqn.total_steps=-5", ">= 1"),
    ("dac.run", ["-m", "sim.duration_s=10,-5", "cas=nocas"], "sim.duration_s=-5", "job #1"),
    ("dac.run", ["cas=nocas", "mdp.solver.discount=1.5"], "mdp.solver.discount", "< 1"),
    ("dac.run", ["-m", "cas=nocas", "seed=0,1", "rate=5,inf"], "rate=inf", "job #1"),
    ("dac.study", ["study.seeds=[0,-1]"], "seed -1", ">= 0"),
    ("dac.study", ["study.rates=[5,1e9]"], "sim.max_airborne", "0 < rate <="),
    ("dac.run", ["cas=bogus"], "cas option 'bogus'", "nocas"),
    # a choice key (not a number): the table's storage for the lookups
    ("dac.run", ["cas=vicas_multi", "cas.q_dtype=float16"], "cas.q_dtype='float16'",
     "must be one of float64, float32"),
    ("dac.run", ["-m", "cas=vicas_sum", "cas.q_dtype=float32,half"], "cas.q_dtype='half'",
     "job #1"),
    # a cross-key check of a module (the model's sigma-point weights), for a CAS without table
    ("dac.run", ["cas=nocas", "mdp.noise.w_other=0.1"], "mdp.noise.w_other=0.1",
     "w_nominal + 10 * w_other must be 1"),
    # a key without a rule: its default's type (a number) is what is checked
    ("dac.train", ["correction.env.dest_range=abc"], "correction.env.dest_range='abc'",
     "a finite number"),
]


@pytest.mark.parametrize("module, args, key, allowed", BAD,
                         ids=[f"{m} {' '.join(a)}" for m, a, _, _ in BAD])
def test_bad_value_one_line_exit_2_nothing_run(module, args, key, allowed, tmp_path,
                                               in_process):
    # in process: the check runs before Hydra or any job starts (the subprocess case below
    # is the same check from a fresh `python -m dac.run`)
    out = in_process(module, [*args, "sweep_id=bad"] if module == "dac.run" else args,
                     tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("error: ") and key in lines[0] and allowed in lines[0], lines[0]
    assert "Traceback" not in out.stderr + out.stdout
    assert not list(tmp_path.rglob("*")), "a rejected command wrote files"


def test_bad_value_from_a_fresh_command_is_one_line_and_exit_2(tmp_path):
    """The same check as a user meets it (one subprocess): one line on stderr, exit 2, no
    traceback, nothing written."""
    module, args, key, allowed = BAD[8]        # a multirun, its second job's value
    out = cli(module, [*args, "sweep_id=bad"], tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and key in lines[0] and allowed in lines[0], out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    assert not list(tmp_path.rglob("*")), "a rejected command wrote files"


@pytest.mark.parametrize("module", ["dac.run", "dac.solve", "dac.train", "dac.study"])
def test_help_of_every_command(module, tmp_path, in_process):
    out = in_process(module, ["--help"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"python -m {module}" in out.stdout and "cas: " in out.stdout
    assert "Traceback" not in out.stderr + out.stdout


def test_two_concurrent_single_runs_never_share_a_folder(tmp_path):
    """Three single runs started together (two of them identical): three folders, each
    holding its own result and its own overrides."""
    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path), PYTHONPATH=str(ROOT))
    seeds = (0, 1, 1)
    procs = [subprocess.Popen([sys.executable, "-m", "dac.run", "cas=nocas", f"seed={s}", *TINY],
                              cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for s in seeds]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    files = sorted((tmp_path / "runs").rglob("airspace.parquet"))
    assert len(files) == 3 and len({f.parent for f in files}) == 3
    found = []
    for f in files:
        seed = int(pd.read_parquet(f)["seed"].iloc[0])
        overrides = (f.parent / ".hydra" / "overrides.yaml").read_text()
        assert f"seed={seed}" in overrides
        assert f"_seed{seed}_" in f.parent.name and "airspace_nocas" in f.parent.name
        found.append(seed)
    assert sorted(found) == sorted(seeds)


def test_parquet_stores_its_keys(tmp_path, in_process):
    out = in_process("dac.run", ["cas=nocas", *TINY], tmp_path)
    assert out.returncode == 0, out.stderr
    (path,) = (tmp_path / "runs").rglob("airspace.parquet")
    df = pd.read_parquet(path)
    keys = results.read_keys(path)
    assert set(keys) == set(results.KEY_COLUMNS)
    for k in results.KEY_COLUMNS:
        assert df[k].iloc[0] == keys[k]
    assert len(keys["result_key"]) == 16 and keys["table_key"] == "" and keys["network_key"] == ""


def sweep(args, outputs, sweep_id="r"):
    """A two-cell sweep (No CAS, VICASMulti on the small table), in process under Hydra's
    basic launcher (the launcher is no part of a cell: joblib's workers are tested by
    `test_sigterm_ends_a_joblib_sweep_and_its_workers_and_a_rerun_resumes`)."""
    from conftest import run_command

    base = ["-m", "cas=nocas,vicas_multi", "mdp=small", "rate=20", *TINY, f"sweep_id={sweep_id}",
            "hydra/launcher=basic"]
    return run_command("dac.run", [*base, *args], outputs)


def test_resume_ignores_paths_and_notices_a_changed_model_version(tmp_path, monkeypatch,
                                                                  small_outputs, small_table):
    shared = [f"paths.artifacts={small_outputs / 'artifacts'}"]   # the session's small table
    first = sweep(shared, tmp_path / "p3")
    assert first.returncode == 0, first.stderr
    files = sorted((tmp_path / "p3" / "multirun" / "r").rglob("*.parquet"))
    assert len(files) == 2
    table_key = {str(pd.read_parquet(f)["cas"].iloc[0]): results.read_keys(f)["table_key"]
                 for f in files}
    # the same sweep from a moved folder, named with a trailing slash: nothing re-simulated
    (tmp_path / "p3").rename(tmp_path / "p4")
    again = sweep(shared, str(tmp_path / "p4") + "/")
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("complete, skipped") == 2, again.stdout
    # a new MODEL_VERSION changes the table key: the table-flying cell runs again, No CAS not
    import dac.table.vi as vi

    monkeypatch.setattr(vi, "MODEL_VERSION", vi.MODEL_VERSION + 1)
    bumped = sweep([f"paths.artifacts={tmp_path / 'bumped'}"], tmp_path / "p4")
    assert bumped.returncode == 0, bumped.stderr
    assert bumped.stdout.count("complete, skipped") == 1, bumped.stdout
    assert "airspace cas=nocas seed=0 rate=20: complete, skipped" in bumped.stdout
    assert "changed: table" in bumped.stderr
    new = {str(pd.read_parquet(f)["cas"].iloc[0]): results.read_keys(f)["table_key"]
           for f in (tmp_path / "p4" / "multirun" / "r").rglob("*.parquet")}
    assert new["nocas"] == table_key["nocas"] == ""
    assert new["vicas_multi"] != table_key["vicas_multi"] != ""


def test_done_cells_are_skipped_before_a_job_starts(tmp_path, in_process):
    # a job writes its .hydra/ folder when it starts: a done cell's must stay untouched
    # (in process: one pending cell at a time runs in the launching process anyway)
    args = ["-m", "cas=nocas", "rate=20", *TINY, "sweep_id=d"]
    cli = in_process
    first = cli("dac.run", [*args, "seed=0"], tmp_path)
    assert first.returncode == 0, first.stderr
    (done,) = (tmp_path / "multirun" / "d").rglob(".hydra/hydra.yaml")
    stamp = done.stat().st_mtime_ns
    two = cli("dac.run", [*args, "seed=0,1"], tmp_path)
    assert two.returncode == 0, two.stderr
    assert two.stdout.count("complete, skipped") == 1, two.stdout
    assert done.stat().st_mtime_ns == stamp
    assert len(list((tmp_path / "multirun" / "d").rglob("airspace.parquet"))) == 2
    # everything done: nothing launched at all
    again = cli("dac.run", [*args, "seed=0,1"], tmp_path)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("complete, skipped") == 2, again.stdout
    assert "Launching" not in again.stdout + again.stderr
    # Hydra's basic sweeper (picked by the user) starts the job, which skips itself
    basic = cli("dac.run", [*args, "seed=0", "hydra/sweeper=basic"], tmp_path)
    assert basic.returncode == 0, basic.stderr
    assert basic.stdout.count("complete, skipped") == 1 and done.stat().st_mtime_ns != stamp


def test_a_lone_pending_cell_runs_in_the_launching_process(tmp_path, in_process):
    """Under the default joblib launcher a multirun with one cell left to run runs it in the
    launching process (Hydra's basic launcher), and one with two starts joblib's workers:
    both write their cells. (The launching process is this one; the workers are real.)"""
    args = ["-m", "cas=nocas", "rate=20", *TINY, "sweep_id=p"]
    cli = in_process
    one = cli("dac.run", [*args, "seed=0"], tmp_path)
    assert one.returncode == 0, one.stderr
    log = one.stdout + one.stderr
    assert "Launching 1 jobs locally" in log and "Joblib" not in log, log
    two = cli("dac.run", [*args, "seed=0,1,2"], tmp_path)
    assert two.returncode == 0, two.stderr
    assert "Joblib.Parallel" in two.stdout + two.stderr and "complete, skipped" in two.stdout
    assert len(list((tmp_path / "multirun" / "p").rglob("airspace.parquet"))) == 3


def test_study_settings_stay_out_of_cells_and_an_added_seed_runs_only_new_cells(
        tmp_path, small_outputs, small_table):
    from dac.study import stage_commands

    commands = stage_commands(["experiment=smoke", "study.seeds=[0,1,2]", "study.jobs=1"])
    for stage in ("solve", "train", "sweep"):
        for cmd in commands[stage]:
            assert not any(a.startswith("study.") for a in cmd), cmd
    shared = [f"paths.artifacts={small_outputs / 'artifacts'}"]   # the session's small table
    one = sweep(["seed=0", "study.seeds=[0]", *shared], tmp_path, sweep_id="s")
    assert one.returncode == 0, one.stderr
    two = sweep(["seed=0,1", "study.seeds=[0,1]", *shared], tmp_path, sweep_id="s")
    assert two.returncode == 0, two.stderr
    assert two.stdout.count("complete, skipped") == 2, two.stdout
    dirs = {p.parent.name for p in (tmp_path / "multirun" / "s").rglob("*.parquet")}
    assert len(dirs) == 4 and not any("study" in d for d in dirs), dirs


def test_cell_written_with_another_config_is_replaced_saying_so(tmp_path, small_outputs,
                                                               small_table):
    shared = [f"paths.artifacts={small_outputs / 'artifacts'}"]   # the session's small table
    assert sweep(shared, tmp_path, sweep_id="w").returncode == 0
    paths = sorted((tmp_path / "multirun" / "w").rglob("*.parquet"))
    nocas, vicas = sorted(paths, key=lambda p: "vicas" in str(p))
    # as a file of an older writer (no keys), and one of another config (other result key)
    df = pd.read_parquet(nocas)
    results.write_parquet(df.drop(columns=list(results.KEY_COLUMNS)), nocas)
    keys = dict(results.read_keys(vicas), result_key="0" * 16)
    results.write_parquet(pd.read_parquet(vicas), vicas, keys=keys)
    out = sweep(shared, tmp_path, sweep_id="w")
    assert out.returncode == 0, out.stderr
    assert f"{nocas}: no keys; running the cell again and replacing it" in out.stderr
    assert f"{vicas}: changed: config; running the cell again and replacing it" in out.stderr
    assert results.read_keys(nocas) is not None
    assert results.read_keys(vicas)["result_key"] != "0" * 16


def _descendants(pid):
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.Error:
        return []


def _wait_for(cond, timeout):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        value = cond()
        if value:
            return value
        time.sleep(0.2)
    return None


def test_sigterm_ends_a_joblib_sweep_and_its_workers_and_a_rerun_resumes(tmp_path):
    import psutil

    args = ["-m", "cas=nocas", "seed=0,1,2,3", "rate=60", "sim.duration_s=3000",
            "sim.progress=false", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
            "sweep_id=k"]
    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path), PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "dac.run", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers = _wait_for(lambda: [p for p in _descendants(proc.pid)
                                 if "python" in p.name().lower()][:2], 120)
    assert workers, "no joblib workers started"
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "SIGTERM: stopping" in err
    gone = _wait_for(lambda: not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE
                                     for p in workers), 20)
    assert gone, "workers still running after SIGTERM"
    for p in (tmp_path / "multirun").rglob("*.parquet"):
        pd.read_parquet(p)  # every parquet left is whole
    assert not [p for p in (tmp_path / "multirun").rglob("*.parquet") if p.stat().st_size == 0]
    done = len(list((tmp_path / "multirun").rglob("*.parquet")))
    rerun = cli("dac.run", args, tmp_path, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert rerun.stdout.count("complete, skipped") == done
    assert len(list((tmp_path / "multirun").rglob("*.parquet"))) == 4


def test_sigterm_ends_a_study_and_its_stage_command(tmp_path):
    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path), PYTHONPATH=str(ROOT))
    # the default grid: its solve runs long enough to be interrupted
    proc = subprocess.Popen([sys.executable, "-m", "dac.study", "study.sims=[airspace]"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    child = _wait_for(lambda: [p for p in _descendants(proc.pid)
                               if "dac.solve" in " ".join(p.cmdline())], 120)
    assert child, "the solve stage never started"
    time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert _wait_for(lambda: not any(p.is_running() for p in child), 20), "dac.solve still runs"
    assert not list((tmp_path / "artifacts").rglob("*.npz")), "a table half-written"


def test_no_progress_bars_in_piped_output(tmp_path):
    """Progress bars only on a terminal: a solve whose output goes to a pipe (a log) prints
    its JSON summary and no tqdm bar."""
    out = cli("dac.solve", ["mdp=small"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert '"states"' in out.stdout.splitlines()[-1]
    for text in (out.stdout, out.stderr):
        assert "value iteration" not in text and "build T" not in text and "\r" not in text


def test_hydra_plugin_scan_imports_neither_optuna_nor_torch():
    """Every job's Hydra scans the plugins (ours included); optuna's import alone costs about
    a second, so the Optuna sweeper imports it only when a search sweeps."""
    code = ("import sys; from hydra.core.plugins import Plugins; Plugins.instance(); "
            "import hydra_plugins.dac_optuna_sweeper.sweeper as s; "
            "print(s.OptunaSweeper is not None, 'optuna' in sys.modules, 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=Path(__file__).resolve().parent.parent)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", "False", "False"]


def test_a_multirun_job_runs_one_thread_unless_basic_or_told():
    """`sim.threads: null` is one thread for a multirun job beside others (joblib, Ray,
    submitit), null (every core) for a single run or the basic launcher's cells; a value
    given is kept."""
    from dac.run import job_threads

    joblib = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"
    basic = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"
    ray = "hydra_plugins.hydra_ray_launcher.ray_local_launcher.RayLocalLauncher"
    assert job_threads(None, True, joblib) == 1
    assert job_threads(None, True, ray) == 1
    assert job_threads(None, True, basic) is None
    assert job_threads(None, False, joblib) is None
    assert job_threads(2, True, joblib) == 2
