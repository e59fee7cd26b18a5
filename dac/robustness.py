"""`python -m dac.robustness experiment=surveillance [overrides]`: does the verdict's ranking
survive real surveillance and unequipped traffic?

Every CAS of `study.surveillance.cas` flies the setting the verdict's rule chose for it on
the verdict's held-out seeds (`dac.analysis.budget.choose`, read from the verdict run at
`study.surveillance.verdict`, by default <paths.multirun>/verdict, which
`python -m dac.publish restore verdict --runs` fills from the committed results) at each
budget of `study.surveillance.budgets`, at each rate, under every surveillance level
(conf/sim/surveillance) x share of unequipped flights, on the reported seeds, the corrected
CAS with every network of `study.surveillance.networks`. No CAS (no knobs) flies as is.
Nothing is chosen here: the settings and each budget's reference (its best CAS on the
held-out seeds) are the verdict's, fixed before these runs.

    python -m dac.robustness experiment=surveillance --plan     # its size, nothing runs
    python -m dac.robustness experiment=surveillance 'study.surveillance.rates=[40]'

Stages (`study.surveillance.stages`): runs (per rate, sweep <study.name>/runs; finished
cells are skipped on a rerun), stress (the stress test, sweep <study.name>/stress, of the
choices at `study.surveillance.stress.rate` under every level, in a sitting whose rates hold
that rate), analysis
(`dac.analysis.robustness.verdict_table` and `stress_table`: the tables surveillance and
surveillance_stress (.csv/.md) and figure surveillance.png into
<paths.figures>/<study.name>). The
choices flown are written first to <paths.multirun>/<study.name>/surveillance.json, the
stage times of every sitting to timings.json beside it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from dac.analysis import budget, pareto, plotting, robustness
from dac.analysis import summary as analysis
from dac.cli import entry
from dac.core.artifacts import atomic_write
from dac.core.config import ConfigError, compose, group_options, require
from dac.frontier import (
    check_sweeps,
    csv_values,
    fmt_value,
    joblib_launcher,
    sweep_command,
    write_stage_times,
)
from dac.study import child_overrides, run_stage

STAGES = ("runs", "stress", "analysis")
RECORD = "surveillance.json"


def settings(cfg) -> dict:
    """The surveillance block of the composed config, as plain containers (checked)."""
    sv = cfg.study.get("surveillance")
    require(sv is not None, "study.surveillance", "missing: run with experiment=surveillance",
            None)
    sv = OmegaConf.to_container(sv, resolve=True)
    for key in ("rates", "seeds", "networks", "cas", "levels", "unequipped"):
        require(len(sv[key]) > 0, f"study.surveillance.{key}", "must be a non-empty list",
                sv[key])
    require(len(sv["seeds"]) >= 2, "study.surveillance.seeds",
            "needs at least 2 seeds (the paired intervals)", sv["seeds"])
    levels = group_options("sim/surveillance")
    bad = [lv for lv in sv["levels"] if lv not in levels]
    require(not bad, "study.surveillance.levels", f"valid: {', '.join(levels)}", bad)
    bad = [f for f in sv["unequipped"] if not 0.0 <= float(f) < 1.0]
    require(not bad, "study.surveillance.unequipped", "shares must be in [0, 1)", bad)
    bad = [s for s in sv.get("stages", STAGES) if s not in STAGES]
    require(not bad, "study.surveillance.stages", f"valid: {', '.join(STAGES)}", bad)
    bad = [d for d in sv["budgets"] if d not in budget.DIRECTIONS]
    require(not bad, "study.surveillance.budgets",
            f"directions valid: {', '.join(budget.DIRECTIONS)}", bad)
    return sv


def verdict_record(sv: dict) -> dict:
    """The verdict run's settings (its verdict.json: grids, held-out seeds)."""
    path = Path(sv["verdict"]) / "verdict.json"
    if not path.exists():
        raise ConfigError(f"study.surveillance.verdict: no verdict run at {sv['verdict']} "
                          f"({path} is missing); restore the committed one with "
                          "`python -m dac.publish restore verdict --runs`")
    return json.loads(path.read_text())


def choices(sv: dict, vd: dict | None = None) -> pd.DataFrame:
    """The verdict's rule on its held-out seeds for the CAS, rates and budgets of `sv`
    (`budget.choose`, knob columns carried), with each budget's best CAS (`best`); `vd`: the
    verdict's record (`verdict_record(sv)`, read when not given)."""
    vd = verdict_record(sv) if vd is None else vd
    grids = vd["grids"]
    tuned = [c for c in sv["cas"] if c != "nocas"]
    bad = [c for c in tuned if c not in grids]
    require(not bad, "study.surveillance.cas",
            f"the verdict tuned only {', '.join(grids)} (and nocas flies as is)", bad)
    rows = budget.load_rows(sv["verdict"], grids)
    rows = rows[(rows["split"] == "tune") & rows["cas"].isin(tuned)] if len(rows) else rows
    for rate in sv["rates"]:
        have = set(rows[rows["rate"] == rate]["cas"]) if len(rows) else set()
        missing = [c for c in tuned if c not in have]
        if missing:
            raise ConfigError(
                f"study.surveillance.rates: rate {rate:g} has no held-out rows of "
                f"{', '.join(missing)} in the verdict at {sv['verdict']} (run the verdict's "
                f"tune stage at that rate first, or restore it); valid rates there: "
                f"{', '.join(f'{r:g}' for r in sorted(set(rows['rate'])))}")
    budgets = {d: {r: [float(b) for b in values] for r in sv["rates"]}
               for d, values in sv["budgets"].items()}
    picked = budget.choose(rows, budgets, pareto.knob_columns(grids))
    return robustness.with_best(picked)


def points(sv: dict, picked: pd.DataFrame, grids: dict, rate) -> list[tuple[str, dict]]:
    """(cas, setting) flown at `rate`: each distinct choice, then No CAS if listed."""
    out = []
    at = picked[(picked["rate"] == rate) & (picked["status"] == "chosen")]
    for _, r in at.iterrows():
        p = (r["cas"], {k: float(r[pareto.knob_name(k)]) for k in grids[r["cas"]]})
        if p not in out:
            out.append(p)
    return out + ([("nocas", {})] if "nocas" in sv["cas"] else [])


def commands(cfg, overrides: list[str], sv: dict, rate, flown) -> list[list[str]]:
    """One `dac.run --multirun` per (cas, setting): every level x share x seed (x network)."""
    conditions = ["sim/surveillance=" + ",".join(sv["levels"]),
                  "sim.equipage.fraction=" + csv_values([float(f) for f in sv["unequipped"]])]
    return [sweep_command(cas, [f"{k}={fmt_value(v)}" for k, v in setting.items()]
                          + conditions, sv["seeds"], rate, f"{cfg.study.name}/runs",
                          sv["networks"], joblib_launcher(cfg), child_overrides(overrides))
            for cas, setting in flown]


def _stress_now(sv: dict) -> bool:
    """The stress test flies in a sitting whose rates hold its rate (its choices are read
    there)."""
    return float(sv["stress"]["rate"]) in [float(r) for r in sv["rates"]]


_ABSENT = object()


def _stress_overrides(overrides: list[str]) -> list[str]:
    """The child overrides a stress cell takes: a `sim.*` key the stress simulator lacks (an
    airspace key such as sim.duration_s) is the airspace runs' alone and is left out."""
    stress = compose(["sim=stress"])
    out = []
    for o in child_overrides(overrides):
        key = o.lstrip("+~").split("=", 1)[0]
        if key.startswith("sim.") and OmegaConf.select(stress, key, default=_ABSENT) is _ABSENT:
            continue
        out.append(o)
    return out


def stress_commands(cfg, overrides: list[str], sv: dict, flown) -> list[list[str]]:
    """The stress test (`sim=stress`) of the points chosen at `study.surveillance.stress.rate`
    under every level (it has no unequipped flights), on the stress seeds, every network;
    the sitting's overrides less the airspace-only `sim.*` keys (`_stress_overrides`)."""
    st = sv["stress"]
    child = _stress_overrides(overrides)
    out = []
    for cas, setting in flown:
        nets = (["cas.train_seed=" + csv_values(sv["networks"])]
                if cas.startswith("corrected_") else [])
        out.append([sys.executable, "-m", "dac.run", "--multirun", "sim=stress", f"cas={cas}",
                    *[f"{k}={fmt_value(v)}" for k, v in setting.items()],
                    "sim/surveillance=" + ",".join(sv["levels"]),
                    "seed=" + csv_values(st["seeds"]), *nets,
                    f"sweep_id={cfg.study.name}/stress", *joblib_launcher(cfg), *child])
    return out


def plan(sv: dict, picked: pd.DataFrame, grids: dict) -> dict:
    """The experiment's size: airspace runs per rate (every cell, done or not)."""
    conditions = len(sv["levels"]) * len(sv["unequipped"]) * len(sv["seeds"])
    per_rate = {}
    for rate in sv["rates"]:
        flown = points(sv, picked, grids, rate)
        per_rate[f"{rate:g}"] = sum(
            conditions * (len(sv["networks"]) if cas.startswith("corrected_") else 1)
            for cas, _ in flown)
    st = sv["stress"]
    stress = 0 if not _stress_now(sv) else sum(len(sv["levels"]) * len(st["seeds"])
                 * (len(sv["networks"]) if cas.startswith("corrected_") else 1)
                 for cas, _ in points(sv, picked, grids, st["rate"]))
    return {"runs_per_rate": per_rate, "runs": sum(per_rate.values()), "stress_cells": stress,
            "conditions": {"levels": sv["levels"], "unequipped": sv["unequipped"],
                           "seeds": len(sv["seeds"]), "networks": len(sv["networks"])}}


def write_record(root: Path, sv: dict, picked: pd.DataFrame, grids: dict | None = None) -> Path:
    """`<root>/surveillance.json`: the settings and the verdict's choices flown (`grids`:
    the verdict's, read from its record when not given)."""
    out = root / RECORD
    out.parent.mkdir(parents=True, exist_ok=True)
    record = {**{k: v for k, v in sv.items() if k != "verdict"},
              "verdict_grids": verdict_record(sv)["grids"] if grids is None else grids,
              "choices": json.loads(picked.to_json(orient="records"))}
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps(record, indent=2))
    return out


def analyse(root: Path, figures: Path) -> pd.DataFrame:
    """The robustness table and figure of the run at `root` from its rows and record."""
    record = json.loads((root / RECORD).read_text())
    raw = analysis.load_kind(root / "runs", "airspace", verbose=False)
    if raw.empty:
        raise ConfigError(f"no airspace rows under {root / 'runs'}: run the runs stage first")
    t = robustness.verdict_table(raw, record["verdict_grids"],
                                 pd.DataFrame(record["choices"]))
    robustness.plot(t, figures)
    plotting.save_table(t, "surveillance", figures, robustness.markdown(t))
    stress = analysis.load_kind(root / "stress", "stress", verbose=False)
    if not stress.empty:
        s = robustness.stress_table(stress, record["verdict_grids"],
                                    pd.DataFrame(record["choices"]), record["stress"]["rate"])
        plotting.save_table(s, "surveillance_stress", figures,
                            robustness.markdown(s, "P(NMAC) over 2-7 aircraft", 3))
    return t


def main(argv: list[str]) -> dict:
    want_plan = "--plan" in argv
    argv = entry.guard([a for a in argv if a != "--plan"], __doc__, "python -m dac.robustness")
    try:
        cfg = compose(argv)
        sv = settings(cfg)
        vd = verdict_record(sv)
        picked = choices(sv, vd)
        grids = vd["grids"]
        size = plan(sv, picked, grids)
        print(json.dumps({"plan": size}, indent=1), flush=True)
        if want_plan:
            return size
        by_rate = {rate: commands(cfg, argv, sv, rate, points(sv, picked, grids, rate))
                   for rate in sv["rates"]}
        check_sweeps([c for cmds in by_rate.values() for c in cmds])
    except ConfigError as err:
        entry.fail(str(err))
    entry.handle_signals()
    root = Path(cfg.paths.multirun) / str(cfg.study.name)
    write_record(root, sv, picked, grids)
    stages = list(sv.get("stages", STAGES))
    timings = {}
    if "runs" in stages:
        for rate, cmds in by_rate.items():
            timings[f"runs_rate{rate:g}_s"] = round(run_stage(f"runs rate {rate:g}", cmds,
                                                              1), 1)
    st = sv["stress"]
    if "stress" in stages and not _stress_now(sv):
        print(f"\n=== stress: not in this sitting (its rate {st['rate']:g} is not in "
              "study.surveillance.rates)", flush=True)
    elif "stress" in stages:
        timings["stress_s"] = round(run_stage(
            f"stress (rate {st['rate']:g}'s choices)",
            stress_commands(cfg, argv, sv, points(sv, picked, grids, st["rate"])), 1), 1)
    if "analysis" in stages:
        t0 = time.perf_counter()
        try:
            analyse(root, Path(cfg.paths.figures) / str(cfg.study.name))
        except ConfigError as err:
            entry.fail(str(err))
        timings["analysis_s"] = round(time.perf_counter() - t0, 1)
    write_stage_times(root, size, stages, sv["rates"], timings)
    print(json.dumps(timings))
    return timings


def cli() -> None:
    main(sys.argv[1:])


if __name__ == "__main__":
    cli()
