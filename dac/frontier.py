"""`python -m dac.frontier experiment=frontier [overrides]`: every CAS's safety-efficiency
frontier, tuned baselines chosen on held-out seeds, corrections retrained on the tuned table.

    python -m dac.frontier experiment=frontier --plan   # the experiment's size, nothing runs
    python -m dac.frontier experiment=frontier          # the whole experiment (resumes)

Stages, each the command a user would type (`dac.run -m`, `dac.study`), run rate by rate in
`study.frontier.rates` order so that a partial run already answers at the first rates:
  tune   each tuned CAS's knob grid and the reference setting on the held-out tune_seeds
         (sweep <study.name>/tune);
  grid   every CAS's knob grid on the reported seeds, the corrected CAS with their first
         network, plus the reference setting with every network (sweep <study.name>/grid);
  casim  (`study.frontier.casim_comparison`) the comparison rows of the rate flown again in
         the CASIM mode on the reported seeds: VICASMulti and MVP at their default and tuned
         settings, the reference setting with every network (sweep <study.name>/casim);
  tuned_table  once the tuned_table_rate has been tuned: `dac.study` for the corrected CAS
         on the VICASMulti table at the weights chosen there (networks trained on it, w_c
         chosen on held-out seeds), flown at every rate (<study.name>/tuned_table);
  analysis     frontiers, dominance, the tuned choice and the comparison table
         (`dac.analysis.pareto.report`, also notebook 08_frontiers), written with a figure to
         <paths.figures>/<study.name>.
The run's settings (grids, rule, each CAS's default setting) are written first to
<paths.multirun>/<study.name>/frontier.json, which the analysis reads.
Every cell is validated before the first stage; finished cells are skipped on a rerun.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from dac.analysis import pareto
from dac.cli import entry
from dac.cli.checks import check_jobs
from dac.core.artifacts import atomic_write
from dac.core.config import ConfigError, compose, require
from dac.study import child_overrides, run_stage, train_seeds

PY = [sys.executable, "-m"]


def settings(cfg) -> dict:
    """The frontier block of the composed config, as plain containers (checked)."""
    fr = cfg.study.get("frontier")
    require(fr is not None, "study.frontier", "missing: run with experiment=frontier", None)
    fr = OmegaConf.to_container(fr, resolve=True)
    require(len(fr["rates"]) > 0, "study.frontier.rates", "needs at least one rate", fr["rates"])
    require(len(fr["seeds"]) > 0, "study.frontier.seeds", "needs at least one seed", fr["seeds"])
    held = set(fr["tune_seeds"]) & set(fr["seeds"])
    require(not held, "study.frontier.tune_seeds",
            "must be held out from study.frontier.seeds (the reported ones)", sorted(held))
    for cas in fr["tuned"]:
        require(cas in fr["grids"], "study.frontier.tuned",
                f"has no grid; valid: {', '.join(fr['grids'])}", cas)
    if fr["tuned_table_cas"]:
        require("vicas_multi" in fr["tuned"], "study.frontier.tuned",
                "must tune vicas_multi: the tuned table is its choice", fr["tuned"])
    ref = fr["reference"]
    require(ref["cas"] in fr["grids"], "study.frontier.reference.cas",
            f"has no grid; valid: {', '.join(fr['grids'])}", ref["cas"])
    for key, value in ref["setting"].items():
        grid = fr["grids"][ref["cas"]]
        require(key in grid and value in grid[key], "study.frontier.reference.setting",
                f"must be a point of {ref['cas']}'s grid {grid}", {key: value})
    return fr


def _fmt(value) -> str:
    """A knob value as Hydra reads it back with the same type: floats keep their point
    (`50.0`, not `50`: an int would key a second copy of the same table)."""
    return repr(float(value)) if isinstance(value, float) else str(value)


def _csv(values) -> str:
    return ",".join(_fmt(v) for v in values)


def _axes(grid: dict) -> list[str]:
    return [f"{k}={_csv(v)}" for k, v in grid.items()]


def _run(cas: str, axes: list[str], seeds, rate, sweep: str, nets, launcher, child):
    corrected = cas.startswith("corrected_")
    return PY + ["dac.run", "--multirun", "sim=airspace", f"cas={cas}", *axes,
                 "seed=" + _csv(seeds), f"rate={_fmt(rate)}",
                 *(["cas.train_seed=" + _csv(nets)] if corrected else []),
                 f"sweep_id={sweep}", *launcher, *child]


def rate_commands(cfg, overrides: list[str], rate) -> dict[str, list[list[str]]]:
    """The tune and grid commands of one take-off rate."""
    fr = settings(cfg)
    name = str(cfg.study.name)
    child = child_overrides(overrides)
    launcher = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={cfg.study.jobs}"]
    nets = train_seeds(cfg.study)
    ref = fr["reference"]
    ref_axes = [f"{k}={_fmt(v)}" for k, v in ref["setting"].items()]
    tune = [_run(c, _axes(fr["grids"][c]), fr["tune_seeds"], rate, f"{name}/tune", nets[:1],
                 launcher, child) for c in fr["tuned"]]
    tune.append(_run(ref["cas"], ref_axes, fr["tune_seeds"], rate, f"{name}/tune", nets[:1],
                     launcher, child))
    grid = [_run(c, _axes(g), fr["seeds"], rate, f"{name}/grid", nets[:1], launcher, child)
            for c, g in fr["grids"].items()]
    if len(nets) > 1:
        grid.append(_run(ref["cas"], ref_axes, fr["seeds"], rate, f"{name}/grid", nets[1:],
                         launcher, child))
    return {"tune": tune, "grid": grid}


def casim_overrides(cfg) -> list[str]:
    """The CASIM mode's simulator behaviours (`study.mode_overrides.casim`) without its
    `cas.*` overrides: the comparison keeps each setting's own knobs (its w_c included)."""
    return [str(o) for o in cfg.study.mode_overrides.casim
            if not str(o).lstrip("+~").startswith("cas.")]


def comparison_points(fr: dict, rate, choice: dict | None) -> list[tuple[str, dict]]:
    """(cas, setting) of the comparison rows at `rate`: VICASMulti and MVP at their default
    setting and (where `choice` has one) their tuned one, and the reference setting; each
    distinct pair once."""
    points = [(c, fr["defaults"][c]) for c in fr["tuned"]]
    for cas, rows in (choice or {}).items():
        row = rows[rows["rate"] == rate]
        if len(row):
            points.append((cas, {k: float(row[pareto.knob_name(k)].iloc[0])
                                 for k in fr["grids"][cas]}))
    points.append((fr["reference"]["cas"], fr["reference"]["setting"]))
    out = []
    for p in points:
        if p not in out:
            out.append(p)
    return out


def casim_commands(cfg, overrides: list[str], rate, choice: dict | None) -> list[list[str]]:
    """The comparison rows of one rate in the CASIM mode, on the reported seeds (the
    corrected CAS with every network); [] unless `study.frontier.casim_comparison`."""
    fr = settings(cfg)
    if not fr.get("casim_comparison", False):
        return []
    fr = {**fr, "defaults": default_settings(fr["grids"])}
    launcher = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={cfg.study.jobs}"]
    child = child_overrides(overrides) + casim_overrides(cfg)
    return [_run(cas, [f"{k}={_fmt(v)}" for k, v in setting.items()], fr["seeds"], rate,
                 f"{cfg.study.name}/casim", train_seeds(cfg.study), launcher, child)
            for cas, setting in comparison_points(fr, rate, choice)]


def tuned_table_command(cfg, overrides: list[str], weights: dict) -> list[str]:
    """`dac.study` of the corrected CAS on the table at `weights` ({dotted key: value})."""
    fr = settings(cfg)
    name = str(cfg.study.name)
    keep = [o for o in overrides if not o.lstrip("+~").startswith("study.frontier")]
    return PY + ["dac.study", *keep, *[f"{k}={_fmt(v)}" for k, v in weights.items()],
                 f"study.name={name}/tuned_table", "study.sims=[airspace]", "study.report=false",
                 "study.cas=[" + ",".join(fr["tuned_table_cas"]) + "]",
                 "study.rates=[" + ",".join(f"{r:g}" for r in fr["rates"]) + "]",
                 "study.seeds=[" + ",".join(map(str, fr["seeds"])) + "]"]


def plan(cfg, overrides: list[str]) -> dict:
    """The experiment's size: tables, networks and airspace runs (every cell, all stages)."""
    fr = settings(cfg)
    nets = train_seeds(cfg.study)
    tables = {v for c, g in fr["grids"].items() if c.startswith("vicas_")
              for v in g.get("mdp.reward.w_conflict", [])}
    runs = {"tune": 0, "grid": 0, "casim": 0}
    for rate in fr["rates"]:
        cmds = rate_commands(cfg, overrides, rate)
        for stage, lst in cmds.items():
            for cmd in lst:
                runs[stage] += _cells(cmd)
        # the tuned settings are not known yet: counted as each tuned CAS's second point
        for cmd in casim_commands(cfg, overrides, rate, None):
            tuned_too = 2 if {f"cas={c}" for c in fr["tuned"]} & set(cmd) else 1
            runs["casim"] += tuned_too * _cells(cmd)
    sel = cfg.study.wc_selection
    n_tuned = len(fr["tuned_table_cas"])
    runs["tuned_table"] = n_tuned * len(nets) * (
        len(fr["rates"]) * len(fr["seeds"]) + len(sel["values"]) * len(sel.seeds)
        * len(sel.rates))
    corrected = [c for c in fr["grids"] if c.startswith("corrected_")]
    # the grids fly each corrected CAS's first network, the reference setting every network;
    # the tuned table is one of the grid's tables, with networks of its own
    networks = len(corrected) + (len(nets) - 1) + n_tuned * len(nets)
    return {"tables": len(tables), "networks": networks,
            "runs": runs, "total_runs": sum(runs.values())}


def _cells(cmd: list[str]) -> int:
    n = 1
    for arg in cmd:
        if "=" in arg and "," in arg and not arg.startswith(("hydra", "study")):
            n *= len(arg.split("=", 1)[1].split(","))
    return n


def check(cfg, overrides: list[str]) -> None:
    """Validate one cell of every command of every rate before anything runs."""
    jobs = []
    for rate in settings(cfg)["rates"]:
        stages = [*rate_commands(cfg, overrides, rate).values(),
                  casim_commands(cfg, overrides, rate, None)]
        for cmds in stages:
            for cmd in cmds:
                cell = []
                for arg in cmd[3:]:
                    if "=" not in arg or arg.startswith(("hydra", "sweep_id")):
                        continue
                    key, value = arg.split("=", 1)
                    cell.append(f"{key}={value.split(',')[0]}")
                jobs.append(cell)
    check_jobs(jobs)


def tuned_weights(choice: dict, rate) -> dict:
    """The table weights of VICASMulti's tuned setting at `rate` (for the tuned table)."""
    g = choice["vicas_multi"]
    row = g[g["rate"] == rate]
    require(len(row) == 1, "study.frontier.tuned_table_rate",
            "has no tuned VICASMulti setting (not a rate of the run?)", rate)
    return {"mdp.reward.w_conflict": float(row["w_conflict"].iloc[0])}


def default_settings(grids: dict) -> dict:
    """Each CAS's knob setting in its own config (the point a single-setting study flies)."""
    out = {}
    for cas, grid in grids.items():
        cfg = compose([f"cas={cas}"])
        out[cas] = {k: float(OmegaConf.select(cfg, k)) for k in grid}
    return out


def write_settings(cfg) -> Path:
    """`<root>/frontier.json`: the run's grids, rule and each CAS's default setting, so the
    analysis (dac.analysis.pareto.report, notebook 08) reads what was flown, not today's config."""
    fr = settings(cfg)
    root = Path(cfg.paths.multirun) / str(cfg.study.name)
    out = root / "frontier.json"
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps({**fr, "defaults": default_settings(fr["grids"])}, indent=2))
    return out


def main(argv: list[str]) -> dict:
    want_plan = "--plan" in argv
    argv = entry.guard([a for a in argv if a != "--plan"], __doc__, "python -m dac.frontier")
    try:
        cfg = compose(argv)
        fr = settings(cfg)
        size = plan(cfg, argv)
        print(json.dumps({"plan": size}), flush=True)
        if want_plan:
            return size
        check(cfg, argv)
    except ConfigError as err:
        entry.fail(str(err))
    entry.handle_signals()
    root = write_settings(cfg).parent
    timings, tuned_table_done = {}, False
    for rate in fr["rates"]:
        for stage, cmds in rate_commands(cfg, argv, rate).items():
            timings[f"{stage}_rate{rate:g}_s"] = round(run_stage(f"{stage} rate {rate:g}",
                                                                 cmds, 1), 1)
        casim = casim_commands(cfg, argv, rate, pareto.choose(root)) \
            if fr.get("casim_comparison", False) else []
        if casim:
            timings[f"casim_rate{rate:g}_s"] = round(run_stage(f"casim rate {rate:g}",
                                                               casim, 1), 1)
        if fr["tuned_table_cas"] and rate == fr["tuned_table_rate"] and not tuned_table_done:
            weights = tuned_weights(pareto.choose(root), rate)
            print(f"=== tuned table: {weights} (VICASMulti's choice at rate {rate:g})", flush=True)
            timings["tuned_table_s"] = round(run_stage(
                "tuned_table", [tuned_table_command(cfg, argv, weights)], 1), 1)
            tuned_table_done = True
    t0 = time.perf_counter()
    pareto.report(root, Path(cfg.paths.figures) / str(cfg.study.name))
    timings["analysis_s"] = round(time.perf_counter() - t0, 1)
    out = Path(cfg.paths.multirun) / str(cfg.study.name) / "timings.json"
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps({"plan": size, **timings}, indent=2))
    print(json.dumps(timings))
    return timings


def cli(argv: list[str] | None = None) -> dict:
    """The console script `dac-frontier`."""
    return main(sys.argv[1:] if argv is None else list(argv))


if __name__ == "__main__":
    cli()
