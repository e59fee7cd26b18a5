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

`experiment=verdict` (a `study.verdict` block instead of `study.frontier`) runs the verdict's
symmetric budget rule (dac.analysis.budget) instead, in stages:
  train   every corrected CAS's networks on every table of its grid (`dac.train`, side by
          side), before any rate;
  tune    per rate, every CAS over its whole knob space on the held-out tune_seeds (the
          corrected CAS with tune_networks; sweep <study.name>/tune);
  report  per rate, the settings the rule chose there for any budget, and the paper's
          settings, on the reported seeds with every network (sweep <study.name>/report);
  analysis  the budget table (CSV + Markdown) and its figure into <paths.figures>/<study.name>.
The run's settings are written first to <paths.multirun>/<study.name>/verdict.json.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from dac.analysis import budget, pareto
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


def fmt_value(value) -> str:
    """A knob value as Hydra reads it back with the same type: floats keep their point
    (`50.0`, not `50`: an int would key a second copy of the same table)."""
    return repr(float(value)) if isinstance(value, float) else str(value)


def csv_values(values) -> str:
    return ",".join(fmt_value(v) for v in values)


def _axes(grid: dict) -> list[str]:
    return [f"{k}={csv_values(v)}" for k, v in grid.items()]


def sweep_command(cas: str, axes: list[str], seeds, rate, sweep: str, nets, launcher, child):
    """The `dac.run --multirun` of one CAS in the airspace: its `axes` (`key=v1,v2`) x seeds
    at `rate` into sweep `sweep`, a corrected CAS with the networks `nets`."""
    corrected = cas.startswith("corrected_")
    return PY + ["dac.run", "--multirun", "sim=airspace", f"cas={cas}", *axes,
                 "seed=" + csv_values(seeds), f"rate={fmt_value(rate)}",
                 *(["cas.train_seed=" + csv_values(nets)] if corrected else []),
                 f"sweep_id={sweep}", *launcher, *child]


def rate_commands(cfg, overrides: list[str], rate) -> dict[str, list[list[str]]]:
    """The tune and grid commands of one take-off rate."""
    fr = settings(cfg)
    name = str(cfg.study.name)
    child = child_overrides(overrides)
    launcher = joblib_launcher(cfg)
    nets = train_seeds(cfg.study)
    ref = fr["reference"]
    ref_axes = [f"{k}={fmt_value(v)}" for k, v in ref["setting"].items()]
    tune = [sweep_command(c, _axes(fr["grids"][c]), fr["tune_seeds"], rate, f"{name}/tune",
                          nets[:1], launcher, child) for c in fr["tuned"]]
    tune.append(sweep_command(ref["cas"], ref_axes, fr["tune_seeds"], rate, f"{name}/tune",
                              nets[:1], launcher, child))
    grid = [sweep_command(c, _axes(g), fr["seeds"], rate, f"{name}/grid", nets[:1], launcher,
                          child) for c, g in fr["grids"].items()]
    if len(nets) > 1:
        grid.append(sweep_command(ref["cas"], ref_axes, fr["seeds"], rate, f"{name}/grid",
                                  nets[1:], launcher, child))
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
    launcher = joblib_launcher(cfg)
    child = child_overrides(overrides) + casim_overrides(cfg)
    return [sweep_command(cas, [f"{k}={fmt_value(v)}" for k, v in setting.items()],
                          fr["seeds"], rate, f"{cfg.study.name}/casim", train_seeds(cfg.study),
                          launcher, child)
            for cas, setting in comparison_points(fr, rate, choice)]


def tuned_table_command(cfg, overrides: list[str], weights: dict) -> list[str]:
    """`dac.study` of the corrected CAS on the table at `weights` ({dotted key: value})."""
    fr = settings(cfg)
    name = str(cfg.study.name)
    keep = [o for o in overrides if not o.lstrip("+~").startswith("study.frontier")]
    return PY + ["dac.study", *keep, *[f"{k}={fmt_value(v)}" for k, v in weights.items()],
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
    commands = []
    for rate in settings(cfg)["rates"]:
        stages = [*rate_commands(cfg, overrides, rate).values(),
                  casim_commands(cfg, overrides, rate, None)]
        commands += [cmd for cmds in stages for cmd in cmds]
    check_sweeps(commands)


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


# ------------------------------------------------------------ the verdict (experiment=verdict) --

def verdict_settings(cfg) -> dict:
    """The verdict block of the composed config, as plain containers (checked), with its
    budgets as {direction: {rate: [budgets]}} under `budgets`."""
    vd = cfg.study.get("verdict")
    require(vd is not None, "study.verdict", "missing: run with experiment=verdict", None)
    vd = OmegaConf.to_container(vd, resolve=True)
    for key in ("rates", "seeds", "tune_seeds", "networks", "tune_networks"):
        require(len(vd[key]) > 0, f"study.verdict.{key}", "must be a non-empty list", vd[key])
    held = set(vd["tune_seeds"]) & set(vd["seeds"])
    require(not held, "study.verdict.tune_seeds",
            "must be held out from study.verdict.seeds (the reported ones)", sorted(held))
    extra = set(vd["tune_networks"]) - set(vd["networks"])
    require(not extra, "study.verdict.tune_networks",
            "must be networks of study.verdict.networks (only those are trained)", sorted(extra))
    require(len(vd["seeds"]) >= 2, "study.verdict.seeds",
            "needs at least 2 reported seeds (the paired intervals)", vd["seeds"])
    verdict_stages(vd)
    fly = vd.pop("fly", None)
    vd["paper_settings"] = vd.get("paper_settings") or {}
    if fly is not None:     # a preset flying some of the grids (experiment=ablation)
        bad = [c for c in fly if c not in vd["grids"]]
        require(not bad, "study.verdict.fly", f"valid: {', '.join(vd['grids'])}", bad)
        vd["grids"] = {c: g for c, g in vd["grids"].items() if c in fly}
        vd["paper_settings"] = {c: s for c, s in vd["paper_settings"].items() if c in fly}
    for cas, setting in vd["paper_settings"].items():
        require(cas in vd["grids"], "study.verdict.paper_settings",
                f"has no grid; valid: {', '.join(vd['grids'])}", cas)
        require(set(setting) == set(vd["grids"][cas]), "study.verdict.paper_settings",
                f"must set every knob of {cas}'s grid: {list(vd['grids'][cas])}", setting)
    try:
        vd["budgets"] = budget.budgets(vd, vd["rates"])
    except ValueError as err:
        raise ConfigError(f"study.verdict budgets: {err}") from None
    return vd


def _corrected(grids: dict) -> list[str]:
    return [c for c in grids if c.startswith("corrected_")]


def _tables(grid: dict) -> list:
    """The table weights a CAS's grid flies (None: the configured table only)."""
    return list(grid.get("mdp.reward.w_conflict", [None]))


def verdict_train_commands(cfg, overrides: list[str], networks=None) -> list[list[str]]:
    """`dac.train` of every network the corrected CAS fly (or of `networks` only), network
    by network: per network seed, every corrected CAS and table. Trained as `cas=<cas>`, so
    a CAS's own correction settings (its encoding, its training environment:
    corrected_closest_airspace's `correction/env: airspace`) key and train its network."""
    vd = verdict_settings(cfg)
    child = child_overrides(overrides)
    cmds = []
    for k in (vd["networks"] if networks is None else networks):
        for cas in _corrected(vd["grids"]):
            for table in _tables(vd["grids"][cas]):
                weights = [] if table is None else [f"mdp.reward.w_conflict={fmt_value(table)}"]
                cmds.append(PY + ["dac.train", f"cas={cas}", *child, *weights, f"seed={k}"])
    return cmds


def joblib_launcher(cfg) -> list[str]:
    return ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={cfg.study.jobs}"]


def verdict_tune_commands(cfg, overrides: list[str], rate) -> list[list[str]]:
    """Every CAS over its whole knob space on the held-out seeds at `rate`."""
    vd = verdict_settings(cfg)
    return [sweep_command(c, _axes(g), vd["tune_seeds"], rate, f"{cfg.study.name}/tune",
                          vd["tune_networks"], joblib_launcher(cfg), child_overrides(overrides))
            for c, g in vd["grids"].items()]


def chosen_points(vd: dict, choices, rate) -> list[tuple[str, dict]]:
    """(cas, setting) flown on the reported seeds at `rate`: every setting the rule chose
    there for some budget (`choices`: budget.choose's rows, knob columns carried), then the
    paper's settings; each distinct pair once."""
    points = []
    at = choices[(choices["rate"] == rate) & (choices["status"] == "chosen")] \
        if len(choices) else choices
    for _, r in at.iterrows():
        points.append((r["cas"], {k: float(r[pareto.knob_name(k)]) for k in vd["grids"][r["cas"]]}))
    points += [(c, {k: float(v) for k, v in s.items()})
               for c, s in vd.get("paper_settings", {}).items()]
    out = []
    for p in points:
        if p not in out:
            out.append(p)
    return out


def verdict_report_commands(cfg, overrides: list[str], rate, points) -> list[list[str]]:
    """The `points` at `rate` on the reported seeds, the corrected CAS with every network."""
    vd = verdict_settings(cfg)
    return [sweep_command(cas, [f"{k}={fmt_value(v)}" for k, v in setting.items()],
                          vd["seeds"], rate, f"{cfg.study.name}/report", vd["networks"],
                          joblib_launcher(cfg), child_overrides(overrides))
            for cas, setting in points]


def _grid_points(grid: dict) -> int:
    n = 1
    for values in grid.values():
        n *= len(values)
    return n


def verdict_plan(cfg, overrides: list[str]) -> dict:
    """The verdict's size: tables, networks, airspace runs (the report's at most: its
    settings are chosen during the run) and the estimated hours here
    (`study.verdict.estimate`: measured seconds per run and per network on this machine)."""
    vd = verdict_settings(cfg)
    grids = vd["grids"]
    tables = {t for g in grids.values() for t in _tables(g) if t is not None}
    networks = {c: len(_tables(grids[c])) * len(vd["networks"]) for c in _corrected(grids)}
    est = vd["estimate"]
    runs = {"tune": 0, "report_at_most": 0}
    commands, seconds = 0, sum(networks.values()) * float(est["network_s"])
    per_rate = {}
    for rate in vd["rates"]:
        n_budgets = len(vd["budgets"]["route"][rate]) + len(vd["budgets"]["nmac"][rate])
        tune = report = 0
        for cas, grid in grids.items():
            nets = len(vd["networks"]) if cas in networks else 1
            tune_nets = len(vd["tune_networks"]) if cas in networks else 1
            tune += _grid_points(grid) * len(vd["tune_seeds"]) * tune_nets
            points = min(_grid_points(grid), n_budgets) + (cas in vd.get("paper_settings", {}))
            report += points * len(vd["seeds"]) * nets
            commands += 1 + points
        runs["tune"] += tune
        runs["report_at_most"] += report
        by_rate = {float(k): float(v) for k, v in est["run_s"].items()}
        require(float(rate) in by_rate, "study.verdict.estimate.run_s",
                "needs a time per run for every rate", rate)
        run_s = by_rate[float(rate)]
        seconds += (tune + report) * run_s
        per_rate[f"{rate:g}"] = {"tune": tune, "report_at_most": report,
                                 "hours_at_most": round((tune + report) * run_s / 3600, 2)}
    seconds += commands * float(est["command_s"])
    return {"tables": len(tables), "networks": sum(networks.values()),
            "networks_per_cas": networks, "tune_networks": len(vd["tune_networks"]),
            "tune_seeds": len(vd["tune_seeds"]), "report_networks": len(vd["networks"]),
            "report_seeds": len(vd["seeds"]), "runs": runs,
            "total_runs_at_most": sum(runs.values()), "per_rate": per_rate,
            "estimated_hours_at_most": round(seconds / 3600, 1)}


VERDICT_STAGES = ("train", "tune", "report", "analysis")


def verdict_stages(vd: dict) -> list[str]:
    """The stages `study.verdict.stages` runs (all by default), checked."""
    stages = list(vd.get("stages", VERDICT_STAGES))
    bad = [s for s in stages if s not in VERDICT_STAGES]
    require(not bad, "study.verdict.stages", f"valid: {', '.join(VERDICT_STAGES)}", bad)
    return stages


def verdict_network_keys(cfg, overrides: list[str]) -> list[str]:
    """The artifact keys of every network the train stage trains (`dac.publish export`
    keeps those that exist, so a partly run verdict keeps the networks it trained)."""
    from dac.core.artifacts import config_hash
    from dac.core.config import compose_many
    from dac.correction.policy import network_key

    jobs = [cmd[len(PY) + 1:] for cmd in verdict_train_commands(cfg, overrides)]
    return [config_hash(network_key(job_cfg)) for _, job_cfg, _ in compose_many(jobs)]


def write_verdict_settings(cfg, overrides: list[str]) -> Path:
    """`<root>/verdict.json`: the run's grids, seeds, networks (and their artifact keys),
    budgets and paper settings."""
    vd = verdict_settings(cfg)
    out = Path(cfg.paths.multirun) / str(cfg.study.name) / "verdict.json"
    settings_ = {k: v for k, v in vd.items() if k != "budgets"}
    settings_["network_keys"] = verdict_network_keys(cfg, overrides)
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps(settings_, indent=2))
    return out


def check_sweeps(commands: list[list[str]]) -> None:
    """Validate the first cell of every `dac.run` command."""
    jobs = []
    for cmd in commands:
        cell = []
        for arg in cmd[3:]:
            if "=" not in arg or arg.startswith(("hydra", "sweep_id")):
                continue
            key, value = arg.split("=", 1)
            cell.append(f"{key}={value.split(',')[0]}")
        jobs.append(cell)
    check_jobs(jobs)


def verdict_main(cfg, argv: list[str], want_plan: bool) -> dict:
    vd = verdict_settings(cfg)
    size = verdict_plan(cfg, argv)
    print(json.dumps({"plan": size}, indent=1), flush=True)
    if want_plan:
        return size
    check_sweeps([c for r in vd["rates"] for c in verdict_tune_commands(cfg, argv, r)])
    entry.handle_signals()
    root = write_verdict_settings(cfg, argv).parent
    carry = pareto.knob_columns(vd["grids"])
    stages = verdict_stages(vd)
    later = [k for k in vd["networks"] if k not in vd["tune_networks"]]
    timings = {}
    if "train" in stages:   # the networks the tuning flies first, the others before a report
        timings["train_tune_networks_s"] = round(run_stage(
            "train (tune networks)", verdict_train_commands(cfg, argv, vd["tune_networks"]),
            int(cfg.study.jobs)), 1)
    for rate in vd["rates"]:
        if "tune" in stages:
            timings[f"tune_rate{rate:g}_s"] = round(run_stage(
                f"tune rate {rate:g}", verdict_tune_commands(cfg, argv, rate), 1), 1)
        if "train" in stages and later and "train_other_networks_s" not in timings:
            timings["train_other_networks_s"] = round(run_stage(
                "train (the other networks)", verdict_train_commands(cfg, argv, later),
                int(cfg.study.jobs)), 1)
        if "report" not in stages:
            continue
        rows = budget.load_rows(root, vd["grids"])
        choices = budget.choose(rows[rows["rate"] == rate],
                                {d: {rate: b[rate]} for d, b in vd["budgets"].items()}, carry)
        points = chosen_points(vd, choices, rate)
        timings[f"report_rate{rate:g}_s"] = round(run_stage(
            f"report rate {rate:g}", verdict_report_commands(cfg, argv, rate, points), 1), 1)
    if "analysis" in stages:
        t0 = time.perf_counter()
        budget.report(root, Path(cfg.paths.figures) / str(cfg.study.name))
        timings["analysis_s"] = round(time.perf_counter() - t0, 1)
    write_stage_times(root, size, stages, vd["rates"], timings)
    print(json.dumps(timings))
    return timings


def write_stage_times(root: Path, size: dict, stages, rates, timings: dict) -> Path:
    """`<root>/timings.json`: this sitting's stage times (s) at the top, and every sitting's
    (stages, rates, code state, times) under `sittings`, so a run split over sittings keeps
    them all."""
    from dac.core.provenance import code_state

    out = root / "timings.json"
    old = json.loads(out.read_text()) if out.exists() else {}
    sittings = [*old.get("sittings", []), {"stages": list(stages), "rates": list(rates),
                                            **code_state(), **timings}]
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps({"plan": size, **timings, "sittings": sittings}, indent=2))
    return out


def main(argv: list[str]) -> dict:
    want_plan = "--plan" in argv
    argv = entry.guard([a for a in argv if a != "--plan"], __doc__, "python -m dac.frontier")
    try:
        cfg = compose(argv)
        if cfg.study.get("verdict") is not None:
            return verdict_main(cfg, argv, want_plan)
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
