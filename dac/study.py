"""`python -m dac.study [overrides]`: the whole study end to end, stage by stage.

    python -m dac.study experiment=smoke     # a few minutes
    python -m dac.study experiment=paper     # the paper's settings

Stages, each the command a user would type, run as a subprocess with the same overrides:
solve the table (`dac.solve`), train each correction (`dac.train`, in parallel when
`study.jobs` > 1), sweep every experiment (`dac.run -m ...` with the joblib launcher) into
`outputs/multirun/<study.name>/<sim>`, render the figures (`dac.report`). A rerun resumes:
artifacts come from the cache and finished sweep cells are skipped. The wall time of each
stage is printed and written to `outputs/multirun/<study.name>/timings.json`.
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

from dac.config import ConfigError, compose, group_options, require

# experiments that depend on the take-off rate (the others run once per CAS and seed)
RATE_SIMS = ("airspace",)
# experiments whose results depend on the simulator mode (study.modes): the only ones run in
# the modes after the first
MODE_SIMS = ("airspace",)
# experiments run for every seed (the others for the first seed only: their own sample
# sizes give their standard errors)
SEEDED_SIMS = ("airspace",)


def _cas_list(study) -> list[str]:
    if study.cas == "all":
        return group_options("cas")
    names = [study.cas] if isinstance(study.cas, str) else list(study.cas)
    valid = group_options("cas")
    for name in names:
        require(name in valid, "study.cas", f"unknown CAS; valid: all, {', '.join(valid)}", name)
    return names


def stage_commands(overrides: list[str]) -> dict[str, list[list[str]]]:
    """The commands of each stage, for the study configured by `overrides`."""
    cfg = compose(overrides)
    study = cfg.study
    require(study.jobs >= 1, "study.jobs", "must be >= 1", study.jobs)
    py = [sys.executable, "-m"]
    cas = _cas_list(study)
    commands: dict[str, list[list[str]]] = {"solve": [py + ["dac.solve", *overrides]]}
    uses_correction = [c for c in cas if c.startswith("corrected_")]
    commands["train"] = [py + ["dac.train", f"correction={enc}", *overrides]
                         for enc in study.encodings
                         if any(c.endswith(enc) for c in uses_correction)]
    sweeps = []
    root = Path(cfg.paths.outputs) / "multirun" / str(study.name)
    modes = list(study.modes)
    require(len(modes) >= 1, "study.modes", "needs at least one mode", modes)
    for mode in modes:
        require(mode in study.mode_overrides, "study.modes",
                f"unknown mode; valid: {', '.join(study.mode_overrides)}", mode)
    for i, mode in enumerate(modes):
        folder = "" if mode == "default" else f"_{mode}"
        for sim in study.sims:
            if i > 0 and sim not in MODE_SIMS:
                continue
            seeds = list(study.seeds) if sim in SEEDED_SIMS else list(study.seeds)[:1]
            args = [f"sim={sim}", "cas=" + ",".join(cas), "seed=" + ",".join(map(str, seeds))]
            if sim in RATE_SIMS:
                args.append("rate=" + ",".join(f"{r:g}" for r in study.rates))
            if sim in MODE_SIMS:
                args += list(study.mode_overrides[mode])
            launcher = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={study.jobs}"]
            sweeps.append(py + ["dac.run", "--multirun", *args,
                                f"sweep_id={study.name}/{sim}{folder}", *launcher, *overrides])
    commands["sweep"] = sweeps
    figures = Path(cfg.paths.outputs) / "figures" / str(study.name)
    commands["figures"] = [py + ["dac.report", "--results", str(root), "--figures", str(figures)]]
    return commands


def run_stage(name: str, commands: list[list[str]], parallel: int) -> float:
    """Run a stage's commands (up to `parallel` at once); returns its wall time in s."""
    t0 = time.perf_counter()
    print(f"\n=== {name}: {len(commands)} command(s)", flush=True)
    pending = list(commands)
    running: list[tuple[subprocess.Popen, list[str]]] = []
    while pending or running:
        while pending and len(running) < parallel:
            cmd = pending.pop(0)
            print("$ " + shlex.join(cmd[1:]), flush=True)
            running.append((subprocess.Popen(cmd), cmd))
        proc, cmd = running.pop(0)
        if proc.wait() != 0:
            for other, _ in running:
                other.terminate()
            raise SystemExit(
                f"error: stage {name} failed ({proc.returncode}): {shlex.join(cmd[1:])}")
    elapsed = time.perf_counter() - t0
    print(f"=== {name}: done in {elapsed:.1f} s", flush=True)
    return elapsed


def main(argv: list[str]) -> dict:
    try:
        commands = stage_commands(argv)
        cfg = compose(argv)
    except ConfigError as err:
        raise SystemExit(f"error: {err}") from None
    timings = {}
    t0 = time.perf_counter()
    for stage, cmds in commands.items():
        # training runs one process per encoding, each single-threaded: run them side by side
        parallel = int(cfg.study.jobs) if stage == "train" else 1
        timings[f"{stage}_s"] = round(run_stage(stage, cmds, parallel), 1)
    timings["total_s"] = round(time.perf_counter() - t0, 1)
    out = Path(cfg.paths.outputs) / "multirun" / str(cfg.study.name) / "timings.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(timings, indent=2))
    print(json.dumps(timings))
    return timings


if __name__ == "__main__":
    main(sys.argv[1:])
