"""`python -m dac.study [overrides]`: the whole study end to end, stage by stage.

    python -m dac.study experiment=smoke     # a few minutes
    python -m dac.study experiment=paper     # the paper's settings

Stages, each the command a user would type, run as a subprocess with the same overrides:
solve the table (`dac.solve`), train each correction network (`dac.train`, one per
encoding and training seed 0..study.train_seeds-1, in parallel when `study.jobs` > 1),
choose each corrected CAS's evaluation w_c by an airspace sweep on traffic seeds held out
from the reported ones (`study.wc_selection`; the choice is written to
`outputs/multirun/<study.name>/wc_selection.json`; the reported sweeps' cells of an earlier,
different choice move to `<study.name>.superseded/`), sweep every experiment (the corrected CAS
with every training seed as the `cas.train_seed` axis; `dac.run -m ...`, joblib launcher) into
`<paths.multirun>/<study.name>/<sim>`, render the figures (`dac.report`) into
`<paths.figures>/<study.name>`. The study's own `study.*` settings configure this command
only: they are not passed on, so they never enter a cell's folder name or result key. Every
experiment x CAS x rate of every sweep, and every seed, is validated before the first stage
starts (exit code 2, one line naming the key). A rerun resumes: artifacts come from the
cache and finished sweep cells (same result key) are skipped, so adding a seed runs only the
new cells. SIGINT/SIGTERM end the running stage and its workers. The wall time of each stage
is printed and written to `<paths.multirun>/<study.name>/timings.json` (the latest run), and
appended, with the run's UTC start time, to `timings_history.jsonl` beside it (every run: a
no-op rerun does not hide the stage times of the run that computed the cells).
"""

from __future__ import annotations

import json
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from dac.cli import entry
from dac.cli.checks import check_jobs
from dac.core.artifacts import atomic_write
from dac.core.config import ConfigError, compose, group_options, in_all_options, require, rule_for

# experiments that depend on the take-off rate (the others run once per CAS and seed)
RATE_SIMS = ("airspace",)
# experiments whose results depend on the simulator mode (study.modes): the only ones run in
# the modes after the first
MODE_SIMS = ("airspace",)
# mode overrides that change only the corrected CAS (their flown weight, destination inputs)
CORRECTED_ONLY = ("cas.", "sim.casim.dest_scale=")
# experiments run for every seed (the others for the first seed only: their own sample
# sizes give their standard errors)
SEEDED_SIMS = ("airspace",)
# illustrations (one picture each): the corrected CAS fly their first network only
ILLUSTRATION_SIMS = ("slices", "trajectories")


def _cas_list(study) -> list[str]:
    if study.cas == "all":
        return in_all_options("cas")
    names = [study.cas] if isinstance(study.cas, str) else list(study.cas)
    valid = group_options("cas")
    for name in names:
        require(name in valid, "study.cas", f"unknown CAS; valid: all, {', '.join(valid)}", name)
    return names


def child_overrides(overrides: list[str]) -> list[str]:
    """The overrides the stage commands get: the user's, less the study's own settings."""
    return [o for o in overrides if not o.lstrip("+~").startswith("study.")]


def check_study(overrides: list[str]) -> None:
    """Validate the study before any stage: every seed, and one cell per experiment, CAS and
    rate (seeds change no other check), composed as its sweep will compose it."""
    cfg = compose(overrides)
    check_study_keys(cfg.study)
    rule = rule_for("seed")
    for seed in list(cfg.study.seeds) + list(cfg.study.wc_selection.get("seeds", [])):
        if not rule.ok(seed):
            raise ConfigError(f"study.seeds: seed {seed!r} out of range; expected "
                              f"{rule.describe()}")
    jobs = []
    child = child_overrides(overrides)
    for sim in cfg.study.sims:
        seed = list(cfg.study.seeds)[0]
        for cas in _cas_list(cfg.study):
            rates = list(cfg.study.rates) if sim in RATE_SIMS else [None]
            for rate in rates:
                cell = [f"sim={sim}", f"cas={cas}", f"seed={seed}"]
                jobs.append(cell + ([f"rate={rate}"] if rate is not None else []) + child)
    check_jobs(jobs)


def _nonempty_list(study, key: str) -> list:
    value = OmegaConf.select(study, key)
    values = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
    require(isinstance(values, list) and len(values) > 0, f"study.{key}",
            "must be a non-empty list", values)
    return values


def check_study_keys(study) -> None:
    """The study's own keys (not part of any cell), checked before the first stage: seeds,
    rates, encodings and the w_c selection's values, seeds, rates and metric."""
    from dac.analysis.results import AIRSPACE_COLUMNS
    from dac.cas.encoding import ENCODINGS

    _nonempty_list(study, "seeds")
    report = study.get("report", True)
    require(isinstance(report, bool), "study.report", "must be true or false", report)
    sel = study.wc_selection
    selecting = len(sel.get("values") or []) > 0      # no values: no selection stage
    rule = rule_for("rate")
    for key in ("rates", "wc_selection.rates") if selecting else ("rates",):
        for rate in _nonempty_list(study, key):
            require(rule.ok(rate), f"study.{key}", f"each rate {rule.describe()}", rate)
    for enc in _nonempty_list(study, "encodings"):
        require(enc in ENCODINGS, "study.encodings", f"each one of {', '.join(ENCODINGS)}", enc)
    if not selecting:
        return
    w_rule = rule_for("cas.w_c")
    for w in _nonempty_list(study, "wc_selection.values"):
        require(isinstance(w, int | float) and w_rule.ok(w), "study.wc_selection.values",
                f"each w_c {w_rule.describe()}", w)
    _nonempty_list(study, "wc_selection.seeds")
    metrics = [c for c in AIRSPACE_COLUMNS if c not in ("cas", "rate", "seed", "wall_s")]
    require(str(sel.metric) in metrics, "study.wc_selection.metric",
            f"must be an airspace result column: {', '.join(metrics)}", sel.metric)


def train_seeds(study) -> list[int]:
    """The training seeds of the study's correction networks: 0 .. study.train_seeds - 1."""
    n = study.get("train_seeds", 1)
    require(rule_for("study.train_seeds").ok(n), "study.train_seeds",
            "must be a positive integer (networks per encoding)", n)
    return list(range(n))


def _csv(values) -> str:
    return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)


def wc_selection_root(cfg) -> Path:
    from dac.analysis.results import WC_SELECTION_DIR

    return Path(cfg.paths.multirun) / str(cfg.study.name) / WC_SELECTION_DIR


def choose_wc(root, metric: str) -> dict[str, float]:
    """{cas: w_c} with the lowest mean `metric` over the selection sweep's rows under `root`
    (rates, held-out seeds and networks pooled; ties go to the smaller w_c)."""
    from dac.analysis.results import load_results

    df = load_results(root)
    require(not df.empty and "w_c" in df, "study.wc_selection",
            f"no selection results under {root}", str(root))
    require(metric in df, "study.wc_selection.metric",
            f"not a result column; valid: {', '.join(sorted(df.columns))}", metric)
    means = df.groupby(["cas", "w_c"])[metric].mean().reset_index()
    means = means.sort_values(["cas", metric, "w_c"], kind="stable")
    return {c: float(g["w_c"].iloc[0]) for c, g in means.groupby("cas")}


def set_aside_superseded(cfg, choice: dict[str, float]) -> list[Path]:
    """Move the cells of the reported sweeps that a corrected CAS of `choice` flew at another
    w_c (an earlier selection's, with the networks of then) out of the study's folder, to
    `<paths.multirun>/<study.name>.superseded/<sweep>/<cell>`; returns their new folders.

    The report reads every result under the study's folder, so a selection that changed
    (other networks, other values) would otherwise leave a second, stale row per CAS. Only
    the modes that fly the selected weight are looked at (casim's cas.w_c=training is its own).
    """
    from dac.analysis.results import read_config

    study = cfg.study
    root = Path(cfg.paths.multirun) / str(study.name)
    aside = root.with_name(f"{root.name}.superseded")   # study.name may be nested (a/b)
    moved = []
    for mode in study.modes:
        if any(str(o).startswith("cas.w_c=") for o in study.mode_overrides[mode]):
            continue
        folder = "" if mode == "default" else f"_{mode}"
        for sim in study.sims:
            sweep = root / f"{sim}{folder}"
            for cell in sorted(sweep.iterdir()) if sweep.is_dir() else []:
                files = sorted(cell.glob("*.parquet"))
                if not files:
                    continue
                try:
                    flown = read_config(files[0])
                except Exception:
                    continue          # unreadable: the sweep's own check deals with it
                if flown is None:
                    continue
                name, w_c = flown.cas.get("name"), flown.cas.get("w_c")
                if name not in choice or isinstance(w_c, str) or float(w_c) == choice[name]:
                    continue
                target = aside / sweep.name / cell.name
                target.parent.mkdir(parents=True, exist_ok=True)
                if target.exists():
                    shutil.rmtree(target)
                cell.rename(target)
                moved.append(target)
    if moved:
        print(f"=== select_wc: {len(moved)} cell(s) flown at an earlier choice moved to {aside}",
              flush=True)
    return moved


def stage_commands(overrides: list[str], wc_choice: dict[str, float] | None = None
                   ) -> dict[str, list[list[str]]]:
    """The commands of each stage, for the study configured by `overrides`.

    The corrected CAS fly every training seed (`cas.train_seed` a sweep axis) at the w_c of
    `wc_choice` (the selection stage's result; the config's cas.w_c where absent).
    """
    from dac.analysis.results import WC_SELECTION_DIR

    cfg = compose(overrides)
    study = cfg.study
    child = child_overrides(overrides)
    py = [sys.executable, "-m"]
    cas = _cas_list(study)
    nets = train_seeds(study)
    commands: dict[str, list[list[str]]] = {"solve": [py + ["dac.solve", *child]]}
    uses_correction = [c for c in cas if c.startswith("corrected_")]
    plain = [c for c in cas if c not in uses_correction]
    commands["train"] = [py + ["dac.train", f"correction={enc}", *child, f"seed={k}"]
                         for enc in study.encodings
                         if any(c.endswith(enc) for c in uses_correction) for k in nets]
    launcher = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={study.jobs}"]
    sel = study.wc_selection
    modes = list(study.modes)
    require(len(modes) >= 1, "study.modes", "needs at least one mode", modes)
    for mode in modes:
        require(mode in study.mode_overrides, "study.modes",
                f"unknown mode; valid: {', '.join(study.mode_overrides)}", mode)
    # a mode that sets cas.w_c itself (casim: `training`) flies no selected weight
    selects_wc = {m: not any(str(o).startswith("cas.w_c=") for o in study.mode_overrides[m])
                  for m in modes}
    commands["select_wc"] = []
    if uses_correction and len(sel["values"]) and any(selects_wc.values()):
        held_out = set(sel.seeds) & set(study.seeds)
        require(not held_out, "study.wc_selection.seeds",
                "must be held out from study.seeds (the reported ones)", sorted(held_out))
        for c in uses_correction:
            commands["select_wc"].append(py + [
                "dac.run", "--multirun", "sim=airspace", f"cas={c}",
                "cas.w_c=" + _csv(sel["values"]), "seed=" + _csv(sel.seeds),
                "rate=" + _csv(sel.rates), "cas.train_seed=" + _csv(nets),
                f"sweep_id={study.name}/{WC_SELECTION_DIR}", *launcher, *child])
    sweeps = []
    for i, mode in enumerate(modes):
        folder = "" if mode == "default" else f"_{mode}"
        for sim in study.sims:
            if i > 0 and sim not in MODE_SIMS:
                continue
            seeds = list(study.seeds) if sim in SEEDED_SIMS else list(study.seeds)[:1]
            args = [f"sim={sim}", "seed=" + ",".join(map(str, seeds))]
            if sim in RATE_SIMS:
                args.append("rate=" + ",".join(f"{r:g}" for r in study.rates))
            # a mode's overrides that only the corrected CAS read go to their sweeps alone
            # (the table CAS's cells keep their folders)
            mode_cas = []
            if sim in MODE_SIMS:
                over = [str(o) for o in study.mode_overrides[mode]]
                mode_cas = [o for o in over if o.startswith(CORRECTED_ONLY)]
                args += [o for o in over if not o.startswith(CORRECTED_ONLY)]
            if sim == "airspace" and study.get("timeseries_every_s", 0):
                args.append(f"sim.timeseries.every_s={study.timeseries_every_s:g}")
            tail = [f"sweep_id={study.name}/{sim}{folder}", *launcher, *child]
            if plain:
                sweeps.append(py + ["dac.run", "--multirun", *args, "cas=" + ",".join(plain),
                                    *tail])
            for c in uses_correction:
                wc = ([] if wc_choice is None or c not in wc_choice or not selects_wc[mode]
                      else [f"cas.w_c={wc_choice[c]:g}"]) + mode_cas
                flown = nets[:1] if sim in ILLUSTRATION_SIMS else nets
                sweeps.append(py + ["dac.run", "--multirun", *args, f"cas={c}", *wc,
                                    "cas.train_seed=" + _csv(flown), *tail])
    commands["sweep"] = sweeps
    root = Path(cfg.paths.multirun) / str(study.name)
    figures = Path(cfg.paths.figures) / str(study.name)
    commands["figures"] = [py + ["dac.report", "--results", str(root), "--figures", str(figures)]
                           ] if study.get("report", True) else []
    return commands


def _artifact_cached(cmd: list[str]) -> bool:
    """Whether a `dac.solve` or `dac.train` command would only find its artifact cached
    (composed and validated as the command would be; any doubt: False, it runs)."""
    from dac.cli.checks import validate

    try:
        cfg = compose(entry.expand_all(cmd[3:]))
        validate(cfg)
        if cmd[2] == "dac.solve":
            from dac.table.vi import table_is_cached
            return table_is_cached(cfg)
        from dac.correction.policy import network_is_cached
        return network_is_cached(cfg)
    except Exception:  # noqa: BLE001 - the command itself reports what is wrong
        return False


def all_done(cmd: list[str]) -> str:
    """Why a stage command need not start, or "" if it must: a `dac.run --multirun` sweep
    whose cells are all done (counted as its own launching process would count them), or a
    `dac.solve` / `dac.train` whose artifact is cached and valid. Any doubt (another sweeper,
    a config it cannot compose here) is "": the command runs and says for itself."""
    if cmd[2:3] in (["dac.solve"], ["dac.train"]):
        return "its artifact is cached" if _artifact_cached(cmd) else ""
    if cmd[2:4] != ["dac.run", "--multirun"]:
        return ""
    from hydra_plugins.dac_sweeper.sweeper import all_cells_done

    try:
        done = all_cells_done(entry.expand_all(cmd[4:]))
    except Exception:  # noqa: BLE001 - the command itself reports what is wrong
        return ""
    return f"all {done} cells complete" if done else ""


def run_stage(name: str, commands: list[list[str]], parallel: int) -> float:
    """Run a stage's commands (up to `parallel` at once), except those with nothing to do
    (`all_done`); returns its wall time in s."""
    t0 = time.perf_counter()
    print(f"\n=== {name}: {len(commands)} command(s)", flush=True)
    pending = []
    for cmd in commands:
        done = all_done(cmd)
        if done:
            print(f"$ {shlex.join(cmd[1:])}\n  {done}: not started",
                  flush=True)
        else:
            pending.append(cmd)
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
    """The study's stages, in order, for the (guarded) command line `argv`."""
    check_study(argv)
    commands = stage_commands(argv)
    cfg = compose(argv)
    timings = {}
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    t0 = time.perf_counter()
    for stage in list(commands):
        if stage == "sweep" and commands["select_wc"]:
            # the held-out selection decides each corrected CAS's w_c; record it
            choice = choose_wc(wc_selection_root(cfg), str(cfg.study.wc_selection.metric))
            out = wc_selection_root(cfg).parent / "wc_selection.json"
            text = json.dumps({"chosen_w_c": choice,
                               "selection": OmegaConf.to_container(cfg.study.wc_selection)},
                              indent=2)
            # rewritten only when it changes: the report's up-to-date check reads its mtime
            if not out.exists() or out.read_text() != text:
                with atomic_write(out) as tmp:
                    tmp.write_text(text)
            print(f"=== select_wc: chose {choice} (written to {out})", flush=True)
            set_aside_superseded(cfg, choice)
            commands["sweep"] = stage_commands(argv, choice)["sweep"]
        # training runs one process per network, each single-threaded: run them side by side
        parallel = int(cfg.study.jobs) if stage == "train" else 1
        timings[f"{stage}_s"] = round(run_stage(stage, commands[stage], parallel), 1)
    timings["total_s"] = round(time.perf_counter() - t0, 1)
    out = Path(cfg.paths.multirun) / str(cfg.study.name) / "timings.json"
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps(timings, indent=2))
    with open(out.with_name("timings_history.jsonl"), "a") as history:
        history.write(json.dumps({"started_utc": started, **timings}) + "\n")
    print(json.dumps(timings))
    return timings


cli = entry.command(main, __doc__, "python -m dac.study", hydra_app=False)

if __name__ == "__main__":
    cli()
