"""`python -m dac.study [overrides]`: the whole study end to end, stage by stage.

    python -m dac.study experiment=smoke     # a few minutes
    python -m dac.study experiment=paper     # the paper's settings

Stages, each the command a user would type, run as a subprocess with the same overrides
(less the study's own `study.*` settings, which configure this command only and so never
enter a cell's folder name or result key): solve the table (`dac.solve`), train each
correction (`dac.train`, in parallel when `study.jobs` > 1), sweep every experiment
(`dac.run -m ...` with the joblib launcher) into `<paths.multirun>/<study.name>/<sim>`,
render the figures (`dac.report`) into `<paths.figures>/<study.name>`. Every cell of every
sweep is validated before the first stage starts (exit code 2, one line naming the key).
A rerun resumes: artifacts come from the cache and finished sweep cells (same result key)
are skipped, so adding a seed runs only the new cells. SIGINT/SIGTERM end the running stage
and its workers. The wall time of each stage is printed and written to
`<paths.multirun>/<study.name>/timings.json`.
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

from dac import entry
from dac.artifacts import atomic_write
from dac.config import ConfigError, check_jobs, compose, group_options, require, rule_for

# experiments that depend on the take-off rate (the others run once per CAS and seed)
RATE_SIMS = ("airspace",)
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


def child_overrides(overrides: list[str]) -> list[str]:
    """The overrides the stage commands get: the user's, less the study's own settings."""
    return [o for o in overrides if not o.lstrip("+~").startswith("study.")]


def _sweep_cells(cfg, sim: str, cas: list[str]) -> dict[str, list]:
    seeds = list(cfg.study.seeds) if sim in SEEDED_SIMS else list(cfg.study.seeds)[:1]
    axes = {"sim": [sim], "cas": cas, "seed": seeds}
    if sim in RATE_SIMS:
        axes["rate"] = list(cfg.study.rates)
    return axes


def stage_commands(overrides: list[str]) -> dict[str, list[list[str]]]:
    """The commands of each stage, for the study configured by `overrides`."""
    cfg = compose(overrides)
    study = cfg.study
    require(isinstance(study.jobs, int) and study.jobs >= 1, "study.jobs",
            "must be an integer >= 1", study.jobs)
    child = child_overrides(overrides)
    py = [sys.executable, "-m"]
    cas = _cas_list(study)
    commands: dict[str, list[list[str]]] = {"solve": [py + ["dac.solve", *child]]}
    uses_correction = [c for c in cas if c.startswith("corrected_")]
    commands["train"] = [py + ["dac.train", f"correction={enc}", *child]
                         for enc in study.encodings
                         if any(c.endswith(enc) for c in uses_correction)]
    sweeps = []
    root = Path(cfg.paths.multirun) / str(study.name)
    for sim in study.sims:
        axes = _sweep_cells(cfg, sim, cas)
        args = [f"{k}=" + ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in vals)
                for k, vals in axes.items()]
        launcher = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={study.jobs}"]
        sweeps.append(py + ["dac.run", "--multirun", *args, f"sweep_id={study.name}/{sim}",
                            *launcher, *child])
    commands["sweep"] = sweeps
    figures = Path(cfg.paths.figures) / str(study.name)
    commands["figures"] = [py + ["dac.report", "--results", str(root), "--figures", str(figures)]]
    return commands


def check_study(overrides: list[str]) -> None:
    """Validate the study before any stage: every seed, and one cell per experiment, CAS and
    rate (seeds change no other check), composed as its sweep will compose it."""
    cfg = compose(overrides)
    rule = rule_for("seed")
    for seed in cfg.study.seeds:
        if not rule.ok(seed):
            raise ConfigError(f"study.seeds: seed {seed!r} out of range; expected "
                              f"{rule.describe()}")
    jobs = []
    child = child_overrides(overrides)
    for sim in cfg.study.sims:
        axes = _sweep_cells(cfg, str(sim), _cas_list(cfg.study))
        for cas in axes["cas"]:
            for rate in axes.get("rate", [None]):
                cell = [f"sim={sim}", f"cas={cas}", f"seed={axes['seed'][0]}"]
                jobs.append(cell + ([f"rate={rate}"] if rate is not None else []) + child)
    check_jobs(jobs)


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
            entry.end_children()
            entry.fail(f"stage {name} failed ({proc.returncode}): {shlex.join(cmd[1:])}",
                       code=1)
    elapsed = time.perf_counter() - t0
    print(f"=== {name}: done in {elapsed:.1f} s", flush=True)
    return elapsed


def main(argv: list[str]) -> dict:
    argv = entry.guard(argv, __doc__, "python -m dac.study")
    try:
        check_study(argv)
        commands = stage_commands(argv)
        cfg = compose(argv)
    except ConfigError as err:
        entry.fail(str(err))
    entry.handle_signals()
    timings = {}
    t0 = time.perf_counter()
    for stage, cmds in commands.items():
        # training runs one process per encoding, each single-threaded: run them side by side
        parallel = int(cfg.study.jobs) if stage == "train" else 1
        timings[f"{stage}_s"] = round(run_stage(stage, cmds, parallel), 1)
    timings["total_s"] = round(time.perf_counter() - t0, 1)
    out = Path(cfg.paths.multirun) / str(cfg.study.name) / "timings.json"
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps(timings, indent=2))
    print(json.dumps(timings))
    return timings


if __name__ == "__main__":
    main(sys.argv[1:])
