"""What a new user following the README meets (issue 34, items 3, 4 and 6): long work is
announced before it starts, Ctrl-C is one line and keeps the training's checkpoint, plain
reruns are cached, and the rough edges (piped progress bars, the report's kernel warnings and
figures folder, `seed=1.5`, the docs' CAS count, console scripts, the cross-check's outputs).
In-process where it can be; one subprocess per behaviour that needs a real command."""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from dac.core.config import compose

ROOT = Path(__file__).resolve().parent.parent

# a training small enough for a test, checkpointed every 100 steps (4 environments)
TINY_TRAINING = ["experiment=correction_smoke", "correction.dqn.learning_starts=100",
                 "correction.dqn.batch_size=32", "correction.dqn.hidden=[8]",
                 "correction.dqn.checkpoint_every=100"]


def cli(module, args, outputs, timeout=300):
    env = dict(os.environ, DAC_OUTPUTS=str(outputs))
    return subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


# ---------------------------------------------------------------- 3. long work announced --

def test_table_solve_is_announced_once_and_draws_no_bar_in_a_pipe(tmp_path, capsys):
    from dac.table.vi import table_from_config, table_path

    cfg = compose(["mdp=small", "mdp.reward.w_conflict=7", f"paths.outputs={tmp_path}"])
    path = table_path(cfg)
    table_from_config(cfg, progress=True)   # a bar wanted, but stderr is no terminal here
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("[build]")]
    assert len(lines) == 1, err
    line = lines[0]
    assert "Q table mdp=small" in line and f"not cached under key {path.stem}" in line
    assert str(path) in line and re.search(r"expected ~[0-9.]+ s", line), line
    assert "conf/measured.yaml" in line
    assert "value iteration" not in err and "build T" not in err, err   # no progress bar
    table_from_config(cfg, progress=True)   # cached now: nothing to announce
    assert "[build]" not in capsys.readouterr().err


def test_expected_time_scales_the_measured_figure_in_conf():
    import yaml

    from dac.core.artifacts import expected_seconds

    ref = yaml.safe_load((ROOT / "conf" / "measured.yaml").read_text())
    seconds, basis = expected_seconds("train", ref["train"]["steps"] / 4)
    assert seconds == pytest.approx(ref["train"]["seconds"] / 4)
    seconds, _ = expected_seconds("solve", 2 * ref["solve"]["states"])
    assert seconds == pytest.approx(2 * ref["solve"]["seconds"])


def test_training_is_announced_and_a_resumed_training_says_so(small_outputs, small_table,
                                                              capsys):
    from dac import train as train_cmd
    from dac.correction.policy import load_or_train, network_path, partial_path_of

    cfg = compose(TINY_TRAINING + ["correction.dqn.total_steps=400", "seed=34",
                                   f"paths.outputs={small_outputs}"])
    path = network_path(cfg)

    def stop(step):
        if step >= 200:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        load_or_train(cfg, progress=True, on_step=stop)   # a bar wanted; stderr is a pipe
    err = capsys.readouterr().err
    assert partial_path_of(path).exists()
    build = [ln for ln in err.splitlines() if ln.startswith("[build]")]
    assert len(build) == 1 and "training the correction network correction=closest" in build[0]
    assert f"not cached under key {path.stem}" in build[0] and "expected ~" in build[0]
    assert "train closest" not in err, err   # no progress bar in a piped log
    # the plain command, piped: it says that it resumes, from where, at which step
    out = train_cmd.run(cfg)
    err = capsys.readouterr().err
    assert not out["cached"]
    assert f"resuming from its partial checkpoint {partial_path_of(path)}" in err, err
    resume = [ln for ln in err.splitlines() if ln.startswith("[resume]")]
    assert len(resume) == 1 and "at step 200 of 400" in resume[0], err


def test_multirun_says_which_networks_it_trains_before_its_first_job(tmp_path, monkeypatch,
                                                                     capsys):
    """`cas=... mdp.reward.w_conflict=250` retrains both networks (correction.reward.w_conflict
    interpolates mdp.reward.w_conflict): said, with the table, before any cell runs."""
    from dac import run
    from dac.cli import entry

    seen = []

    def fake_cell(cfg, out_dir, choices, overrides):
        seen.append(capsys.readouterr().err)
        return {"path": str(out_dir), "skipped": True, "objectives": None}

    monkeypatch.setattr(run, "run_cell", fake_cell)
    monkeypatch.setattr(entry, "handle_signals", lambda worker=False: None)
    monkeypatch.setattr(sys, "argv", ["dac.run"])
    run.cli(["-m", "cas=corrected_sector,corrected_closest", "mdp=small",
             "mdp.reward.w_conflict=250", "rate=20", f"paths.outputs={tmp_path}",
             "hydra/launcher=basic"])
    assert len(seen) == 2
    plan = [ln for ln in seen[0].splitlines() if ln.startswith("[plan]")]
    assert len(plan) == 3, seen[0]
    assert sum("solves the Q table mdp=small" in ln for ln in plan) == 1
    for name in ("sector", "closest"):
        assert sum(f"trains the correction network correction={name} " in ln
                   for ln in plan) == 1, plan
    assert all("expected ~" in ln and "not cached under key" in ln for ln in plan)
    out = capsys.readouterr().out
    sweeps = list((tmp_path / "multirun").iterdir())
    assert len(sweeps) == 1 and sweeps[0].name.startswith("sweep-")
    assert out.strip().splitlines()[-1] == f"next: python -m dac.report --results {sweeps[0]}"


def test_ctrl_c_in_a_training_is_one_line_and_keeps_its_checkpoint(tmp_path, small_outputs,
                                                                   small_table):
    from dac.correction.policy import network_path, partial_path_of

    args = TINY_TRAINING + ["correction.dqn.total_steps=2000000", "seed=35",
                            f"paths.artifacts={small_outputs / 'artifacts'}"]
    partial = partial_path_of(network_path(compose(args)))
    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path))
    proc = subprocess.Popen([sys.executable, "-m", "dac.train", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while not partial.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.5)
        assert partial.exists(), proc.communicate(timeout=30)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGINT, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    stop = [ln for ln in err.splitlines() if ln.startswith("SIGINT")]
    assert len(stop) == 1, err
    assert f"its partial checkpoint {partial} is kept" in stop[0], err
    assert partial.exists()
    assert not [p for p in partial.parent.iterdir() if p.name.endswith(".tmp")]


def test_replay_ends_on_ctrl_c_without_a_traceback(monkeypatch):
    """dac.replay may train a network or solve a table: its SIGINT handler is installed."""
    from dac import replay
    from dac.cli import entry

    calls = []
    monkeypatch.setattr(entry, "handle_signals", lambda worker=False: calls.append(worker))
    monkeypatch.setattr(replay, "replay", lambda rest, mine: {
        "frames": 0, "path": "x", "format": "gif", "capture_s": 0.0, "render_s": 0.0,
        "render_cpu_s": 0.0})
    replay.main(["mdp=small", "cas=nocas"])
    assert calls == [False]


# ---------------------------------------------------------------- 4. reruns cached -------

def test_single_run_already_complete_is_not_flown_again(tmp_path, capsys):
    from dac import run

    over = ["sim=airspace", "cas=nocas", "mdp=small", "sim.duration_s=20", "sim.n_initial=10",
            "rate=5", f"paths.outputs={tmp_path}"]
    cfg = compose(over)
    folder = tmp_path / "runs" / "2020-01-01" / "00-00-00_airspace_nocas_rate5_seed0_x"
    done = run.run_cell(cfg, folder, {"cas": "nocas"}, over)
    capsys.readouterr()
    with pytest.raises(SystemExit) as ended:
        run._prepare(list(over))
    assert ended.value.code == 0
    out = capsys.readouterr().out
    assert f"complete, not flown again -> {done['path']}" in out, out
    # --force, or force=true, flies it again; another rate is another result
    assert run._prepare(over + ["--force"]) == over + ["force=true"]
    assert run._prepare(over + ["force=true"]) == over + ["force=true"]
    assert run._prepare(over[:-2] + ["rate=6", over[-1]]) == over[:-2] + ["rate=6", over[-1]]
    # force=true in the cell itself flies a complete cell again
    again = run.run_cell(compose(over + ["force=true"]), folder, {"cas": "nocas"}, over)
    assert not again["skipped"]


def test_default_sweep_folder_is_named_by_its_overrides():
    from hydra_plugins.dac_sweeper.sweeper import with_default_sweep_id

    a = with_default_sweep_id(["-m", "cas=nocas,mvp", "rate=5,10"])
    b = with_default_sweep_id(["-m", "rate=5,10", "cas=nocas,mvp", "hydra.launcher.n_jobs=1"])
    c = with_default_sweep_id(["-m", "cas=nocas,mvp", "rate=5,20"])
    ids = [next(x for x in argv if x.startswith("sweep_id=")) for argv in (a, b, c)]
    assert ids[0] == ids[1] != ids[2] and ids[0].startswith("sweep_id=sweep-")
    # a name given, or one the experiment sets, is kept
    assert with_default_sweep_id(["-m", "rate=5,10", "sweep_id=mine"]) == \
        ["-m", "rate=5,10", "sweep_id=mine"]
    assert with_default_sweep_id(["-m", "experiment=reward_grid"]) == \
        ["-m", "experiment=reward_grid"]


def test_the_same_multirun_typed_twice_does_the_work_once(tmp_path, in_process):
    args = ["-m", "cas=nocas", "rate=5,10", "mdp=small", "sim.duration_s=20",
            "sim.n_initial=10", "hydra.launcher.n_jobs=1"]
    cli = in_process
    first = cli("dac.run", args, tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout.count(" -> ") == 2 and "complete, skipped" not in first.stdout
    second = cli("dac.run", args, tmp_path)
    assert second.returncode == 0, second.stderr
    assert second.stdout.count("complete, skipped") == 2, second.stdout
    sweeps = list((tmp_path / "multirun").iterdir())
    assert len(sweeps) == 1, sweeps
    assert f"next: python -m dac.report --results {sweeps[0]}" in second.stdout


# ---------------------------------------------------------------- 6. rough edges ---------

def test_seed_with_a_fraction_is_a_type_error_not_a_range_error(capsys):
    from dac.cli import entry

    with pytest.raises(SystemExit) as ended:
        entry.guard(["seed=1.5"])
    assert ended.value.code == 2
    err = capsys.readouterr().err
    assert "seed=1.5: not an integer" in err and "out of range" not in err, err


def test_report_kernel_prints_no_tcp_warning(tmp_path, capfd):
    from dac import report

    nb = tmp_path / "00_tiny.py"
    nb.write_text("# %%\nprint('[wrote] nothing')\n")
    r = report.execute_notebook(nb, tmp_path, tmp_path / "figures", save_executed=False)
    assert r["ok"], r
    captured = capfd.readouterr()
    assert "without encryption" not in captured.err + captured.out


def test_report_of_each_sweep_goes_to_its_own_figures_folder(tmp_path):
    from dac.report import default_figures

    d = {"multirun": tmp_path / "multirun", "figures": tmp_path / "figures",
         "results": tmp_path / "multirun"}
    a = default_figures(tmp_path / "multirun" / "sweep-a", d)
    b = default_figures(tmp_path / "multirun" / "study" / "airspace", d)
    assert a == tmp_path / "figures" / "sweep-a" and b == tmp_path / "figures/study/airspace"
    assert default_figures(tmp_path / "multirun", d) == tmp_path / "figures"
    assert default_figures(tmp_path / "elsewhere" / "mine", d) == tmp_path / "figures/mine"


WORDS = {5: "five", 6: "six", 7: "seven", 8: "eight", 9: "nine", 10: "ten"}


def test_configuration_doc_counts_every_cas_and_names_every_experiment():
    text = (ROOT / "docs" / "use" / "configuration.md").read_text()
    rows = {ln.split("|")[1].strip(" `"): ln for ln in text.splitlines()
            if ln.startswith("| `")}
    cas = sorted(p.stem for p in (ROOT / "conf" / "cas").glob("*.yaml")
                 if not p.stem.startswith("_"))
    assert f"the {WORDS[len(cas)]} " in rows["cas"], rows["cas"]
    assert all(f"`{c}`" in rows["cas"] for c in cas), rows["cas"]
    for exp in (p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml")):
        assert f"`{exp}`" in rows["experiment"], exp


def test_every_command_has_a_console_script():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    commands = sorted(p.stem for p in (ROOT / "dac").glob("*.py")
                      if 'if __name__ == "__main__"' in p.read_text())
    targets = {v.split(":")[0].removeprefix("dac."): v for v in scripts.values()}
    assert sorted(targets) == commands
    for name in commands:
        assert f"dac-{name}" in scripts
        module, func = targets[name].split(":")
        assert callable(getattr(importlib.import_module(module), func))


def test_bluesky_crosscheck_writes_under_dac_outputs(tmp_path, monkeypatch):
    script = ROOT / "benchmarks" / "peers" / "bluesky_crosscheck.py"
    spec = importlib.util.spec_from_file_location("bluesky_crosscheck_flow", script)
    cc = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = cc
    spec.loader.exec_module(cc)
    monkeypatch.setattr(cc, "crosscheck", lambda args: {"rows": []})
    monkeypatch.setenv("DAC_OUTPUTS", str(tmp_path / "outs"))
    monkeypatch.chdir(tmp_path)
    cc.main(["--rate", "7", "--seed", "3"])
    assert (tmp_path / "outs" / "crosscheck" / "bluesky_7_3.json").exists()
    assert not (tmp_path / "outputs").exists()
