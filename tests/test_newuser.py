"""What a new user hits, driven as a user would: resume keys, hints, damaged checkpoints,
unwritable outputs, early validation (issue 22). The commands run in process
(`conftest.run_command`: the same console script, without a fresh interpreter's start-up)
but where separate processes are the point (two identical sweeps started together)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def cli(module, args, outputs, timeout=None, **env):
    """The command in process (`timeout` is the subprocess's, kept for the callers)."""
    from conftest import run_command

    return run_command(module, args, outputs, **env)


def skipped_cells(out) -> set[str]:
    return {line.split(":")[0].split(" cas=")[1].split()[0]
            for line in out.stdout.splitlines() if "complete, skipped" in line}


def test_resume_reruns_only_the_cells_that_fly_a_change(tmp_path, small_outputs, small_table):
    """No CAS flies no table and no network; VICASMulti flies the table, not the network."""
    base = ["-m", "sim=airspace", "mdp=small", "rate=20", "seed=1", "sim.duration_s=20",
            "sim.n_initial=10", "sweep_id=resume",
            f"paths.artifacts={small_outputs / 'artifacts'}",    # the session's small table
            # one folder per CAS whatever the other overrides: as if the change were made in
            # conf/ (an override would otherwise name a new folder)
            "hydra.sweep.subdir=${cas.name}",
            "hydra/launcher=basic"]    # the launcher is no part of a cell
    first = cli("dac.run", base + ["cas=nocas,vicas_multi"], tmp_path)
    assert first.returncode == 0, first.stderr
    # a change to the correction: neither cell flies it
    again = cli("dac.run", base + ["cas=nocas,vicas_multi", "correction.w_c=0.3"], tmp_path)
    assert again.returncode == 0, again.stderr
    assert skipped_cells(again) == {"nocas", "vicas_multi"}, again.stdout + again.stderr
    # a change to the table's mdp: No CAS does not fly it
    mdp = cli("dac.run", base + ["cas=nocas", "mdp.solver.discount=0.9"], tmp_path)
    assert mdp.returncode == 0, mdp.stderr
    assert skipped_cells(mdp) == {"nocas"}, mdp.stdout + mdp.stderr
    # ... but it does fly the advisories' turn rates (the simulator's kinematics)
    rates = cli("dac.run", base + ["cas=nocas", "mdp.turn_rates_deg_s=[-9,-5,0,5,9]"],
                tmp_path)
    assert rates.returncode == 0, rates.stderr
    assert skipped_cells(rates) == set(), rates.stdout


def test_damaged_checkpoint_prints_that_training_restarts(tmp_path, small_outputs, small_table):
    from dac.core.config import compose
    from dac.correction.policy import network_path, partial_path_of

    args = ["experiment=correction_smoke", "correction.dqn.total_steps=200",
            "correction.dqn.learning_starts=100", "correction.dqn.batch_size=32",
            "correction.dqn.hidden=[8]", "correction.dqn.checkpoint_every=100",
            f"paths.artifacts={small_outputs / 'artifacts'}"]    # the session's small table
    partial = partial_path_of(network_path(compose(args)))
    partial.parent.mkdir(parents=True, exist_ok=True)
    partial.write_bytes(b"PK\x03\x04 truncated at 800k steps")
    out = cli("dac.train", args, tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"[note] {partial}: damaged checkpoint" in out.stderr
    assert "training restarts from step 0" in out.stderr
    assert "trained correction network" in out.stdout


def test_missing_network_hint_is_the_command_that_builds_it(tmp_path, small_outputs,
                                                            small_table):
    """Under experiment=smoke the hint names experiment=smoke (the command that builds that
    network); with overrides of the training it says to add them."""
    art = tmp_path / "art"
    art.mkdir()
    (art / "qtable").symlink_to(small_outputs / "artifacts" / "qtable")   # no network here
    args = ["experiment=smoke", "cas=corrected_closest", "cas.train_if_missing=false",
            "sim=airspace", "sim.duration_s=10", "sim.n_initial=5", "rate=5",
            f"paths.artifacts={art}"]
    out = cli("dac.run", args, tmp_path)
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    hint = out.stderr.split("build it with: ")[1].strip()
    assert hint == "python -m dac.train experiment=smoke correction=closest mdp=small seed=0"
    other = cli("dac.run", args + ["correction.dqn.total_steps=200"], tmp_path)
    hint = other.stderr.split("build it with: ")[1].strip()
    assert hint.startswith("python -m dac.train correction=closest mdp=small seed=0 plus the "
                           "overrides of correction.*"), hint


def test_make_lab_allows_root_only_as_root():
    out = subprocess.run(["make", "-n", "lab"], cwd=ROOT, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    lab = [line for line in out.stdout.splitlines() if "jupyter lab" in line]
    assert len(lab) == 1
    assert ("--allow-root" in lab[0]) == (os.geteuid() == 0)


@pytest.mark.parametrize("outputs", ["/proc/dac-outputs", "file"])
def test_unwritable_outputs_are_one_line_naming_the_folder(tmp_path, outputs):
    """Missing under /proc (cannot be made), or a file in the folder's place (root ignores
    permission bits, so a read-only folder cannot be made here): one line, exit 2."""
    if outputs == "file":
        outputs = tmp_path / "outputs"
        outputs.write_text("not a folder")
    for module, args in [("dac.run", ["sim=airspace", "cas=nocas", "sim.duration_s=5"]),
                         ("dac.run", ["-m", "sim=airspace", "cas=nocas", "seed=0,1"]),
                         ("dac.solve", ["mdp=small"])]:
        out = cli(module, args, outputs, timeout=120)
        assert out.returncode == 2, (module, args, out.stderr[-2000:])
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: cannot write paths.outputs = ")
        assert str(outputs) in lines[0]


def test_report_to_unwritable_figures_is_one_line(tmp_path):
    import pandas as pd

    from dac.analysis.results import write_parquet

    write_parquet(pd.DataFrame([{"cas": "nocas", "rate": 5.0, "seed": 0, "nmac_paper": 1.0}]),
                  tmp_path / "res" / "x" / "airspace.parquet")
    out = subprocess.run([sys.executable, "-m", "dac.report", "--results",
                          str(tmp_path / "res"), "--figures", "/proc/dac-figures"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write the figures folder /proc/dac-figures" in lines[0]


@pytest.mark.parametrize("bad, key", [
    ("study.wc_selection.metric=bogus", "study.wc_selection.metric"),
    ("study.wc_selection.values=[2.0]", "study.wc_selection.values"),
    ("study.wc_selection.rates=[-1]", "study.wc_selection.rates"),
    ("study.seeds=[]", "study.seeds"),
    ("study.encodings=[bogus]", "study.encodings"),
])
def test_study_keys_are_checked_before_the_first_stage(tmp_path, bad, key):
    out = cli("dac.study", ["experiment=smoke", bad], tmp_path, timeout=120)
    assert out.returncode == 2, out.stdout[-1000:] + out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {key}"), lines
    assert "===" not in out.stdout                       # no stage started
    assert not list((tmp_path / "artifacts").rglob("*.npz")) and not list(
        (tmp_path / "artifacts").rglob("*.pt"))               # nothing was solved or trained


def test_run_refuses_an_unknown_added_top_level_key(tmp_path):
    out = cli("dac.run", ["sim=airspace", "cas=nocas", "+bogus=1"], tmp_path, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: +bogus: unknown top-level key")


def test_identical_concurrent_sweeps_compute_each_cell_once(tmp_path):
    """Two processes (the point of it): each cell computed by one of them, skipped by the
    other."""
    args = ["-m", "sim=airspace", "cas=nocas", "seed=0,1,2", "rate=20", "sim.duration_s=30",
            "sim.n_initial=10", "sweep_id=twins"]
    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path))
    procs = [subprocess.Popen([sys.executable, "-m", "dac.run", *args], cwd=ROOT, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [e[-2000:] for _, e in outs]
    stdout = "".join(o for o, _ in outs)
    computed = [line for line in stdout.splitlines()
                if line.startswith("airspace cas=nocas") and "nmac_paper=" in line]
    skipped = [line for line in stdout.splitlines() if "complete, skipped" in line]
    assert len(computed) == 3 and len(skipped) == 3, stdout


def test_search_refuses_another_experiment_and_fails_interrupted_trials(tmp_path, small_outputs,
                                                                       small_table):
    """A search continued with another sim.duration_s is refused with one line (its trials
    would mix two experiments); a trial left RUNNING by a killed sweep is marked FAIL."""
    pytest.importorskip("optuna")
    import optuna
    import pandas as pd

    art = tmp_path / "art"
    art.mkdir()
    (art / "qtable").symlink_to(small_outputs / "artifacts" / "qtable")
    args = ["-m", "experiment=reward_search", "mdp=small", "cas=vicas_multi", "rate=5",
            "sim.duration_s=20", "sim.n_initial=5", "search.seeds=[0]",
            "search.objectives=[nmac_paper,alert_frac]", "hydra.sweeper.n_trials=1",
            f"paths.artifacts={art}"]
    first = cli("dac.run", args, tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    sweep = tmp_path / "multirun" / "reward_search" / "vicas_multi_rate5"
    other = cli("dac.run", [a.replace("duration_s=20", "duration_s=40") for a in args],
                tmp_path)
    assert other.returncode == 2, other.stderr[-3000:]
    lines = [ln for ln in other.stderr.strip().splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and "sim.duration_s" in lines[0] and str(sweep) in lines[0], lines
    assert "Traceback" not in other.stderr and other.stderr.strip().endswith(lines[0])
    # a killed sweep's trial: RUNNING in the storage
    study = optuna.load_study(study_name="reward_search/vicas_multi_rate5",
                              storage=f"sqlite:///{sweep}/optuna.db")
    running = study.ask().number
    again = cli("dac.run", [a.replace("n_trials=1", "n_trials=0") for a in args], tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    trials = pd.read_parquet(sweep / "trials.parquet")
    assert trials.set_index("trial").loc[running, "state"] == "FAIL"
    assert (trials["duration_s"] == 20).all()


def _immutable(folder: Path) -> bool:
    """Make `folder` immutable (chattr +i: what stops even root from writing); False where
    the file system or the container does not allow it."""
    return subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode == 0


def test_read_only_outputs_are_one_line_naming_the_folder(tmp_path):
    outputs = tmp_path / "outputs"
    outputs.mkdir()
    if not _immutable(outputs):
        pytest.skip("chattr +i is not allowed here (needs root on ext4 or similar)")
    try:
        for module, args in [("dac.run", ["sim=airspace", "cas=nocas", "sim.duration_s=5"]),
                             ("dac.solve", ["mdp=small"])]:
            out = cli(module, args, outputs, timeout=120)
            assert out.returncode == 2, (module, out.stderr[-2000:])
            lines = out.stderr.strip().splitlines()
            assert len(lines) == 1, lines
            assert lines[0].startswith(f"error: cannot write paths.outputs = {outputs}")
        assert list(outputs.iterdir()) == []
    finally:
        subprocess.run(["chattr", "-i", str(outputs)], check=True)


def test_full_disk_mid_run_is_one_line_and_leaves_no_partial_file(tmp_path, monkeypatch):
    import errno

    import pyarrow.parquet as pq

    def full(table, where, **kwargs):   # the disk fills up halfway through the result file
        with open(where, "wb") as f:
            f.write(b"PAR1 half a file")
        raise OSError(errno.ENOSPC, "No space left on device", str(where))

    monkeypatch.setattr(pq, "write_table", full)
    outputs = tmp_path / "outputs"
    out = cli("dac.run", ["sim=airspace", "cas=nocas", "sim.duration_s=5"], outputs)
    assert out.returncode == 2, out.stderr[-2000:]
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: could not write "), lines
    assert "No space left on device" in lines[0] and "rerun to resume" in lines[0]
    written = [p.name for p in outputs.rglob("*") if p.is_file() and ".hydra" not in p.parts]
    # the cell lock (a filelock, empty) stays; no result file or temp file of one
    assert not [n for n in written if "parquet" in n and not n.endswith(".lock")], written
