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
  tuned_table  once the tuned_table_rate has been tuned: `dac.study` for the corrected CAS
         on the VICASMulti table at the weights chosen there (networks trained on it, w_c
         chosen on held-out seeds), flown at every rate (<study.name>/tuned_table);
  analysis     frontiers, dominance, the tuned choice and the comparison table
         (`dac.pareto`), written with a figure to <paths.figures>/<study.name>.
Every cell is validated before the first stage; finished cells are skipped on a rerun.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from dac import entry
from dac.artifacts import atomic_write
from dac.config import ConfigError, check_jobs, compose, require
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


def tuned_table_command(cfg, overrides: list[str], weights: dict) -> list[str]:
    """`dac.study` of the corrected CAS on the table at `weights` ({dotted key: value})."""
    fr = settings(cfg)
    name = str(cfg.study.name)
    keep = [o for o in overrides if not o.lstrip("+~").startswith("study.frontier")]
    return PY + ["dac.study", *keep, *[f"{k}={_fmt(v)}" for k, v in weights.items()],
                 f"study.name={name}/tuned_table", "study.sims=[airspace]",
                 "study.cas=[" + ",".join(fr["tuned_table_cas"]) + "]",
                 "study.rates=[" + ",".join(f"{r:g}" for r in fr["rates"]) + "]",
                 "study.seeds=[" + ",".join(map(str, fr["seeds"])) + "]"]


def plan(cfg, overrides: list[str]) -> dict:
    """The experiment's size: tables, networks and airspace runs (every cell, all stages)."""
    fr = settings(cfg)
    nets = train_seeds(cfg.study)
    tables = {v for c, g in fr["grids"].items() if c.startswith("vicas_")
              for v in g.get("mdp.reward.w_conflict", [])}
    runs = {"tune": 0, "grid": 0}
    for rate in fr["rates"]:
        cmds = rate_commands(cfg, overrides, rate)
        for stage, lst in cmds.items():
            for cmd in lst:
                runs[stage] += _cells(cmd)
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
        for cmds in rate_commands(cfg, overrides, rate).values():
            for cmd in cmds:
                cell = []
                for arg in cmd[3:]:
                    if "=" not in arg or arg.startswith(("hydra", "sweep_id")):
                        continue
                    key, value = arg.split("=", 1)
                    cell.append(f"{key}={value.split(',')[0]}")
                jobs.append(cell)
    check_jobs(jobs)


def choose(cfg) -> dict:
    """The tuned settings per CAS and rate, from the tune sweep (see dac.pareto)."""
    from dac import analysis, pareto

    fr = settings(cfg)
    root = Path(cfg.paths.multirun) / str(cfg.study.name) / "tune"
    rows = pareto.knob_rows(analysis.load_kind(root, "airspace", verbose=False), fr["grids"])
    tune = pareto.knob_summary(rows, fr["grids"])
    ref = tune[tune["cas"] == fr["reference"]["cas"]]
    return {c: pareto.choose_tuned(tune, c, ref) for c in fr["tuned"]}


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


def _knob_label(setting: dict) -> str:
    from dac.pareto import knob_name

    return " ".join(f"{knob_name(k)}={v:g}" for k, v in setting.items())


def report(cfg, figures=None) -> dict[str, object]:
    """Frontiers, dominance, the tuned choice and the comparison table from the experiment's
    sweeps; tables (CSV + Markdown) and the figure into `figures` (default
    <paths.figures>/<study.name>). Returns the tables."""
    import pandas as pd

    from dac import analysis, pareto, plotting

    fr = settings(cfg)
    root = Path(cfg.paths.multirun) / str(cfg.study.name)
    figures = Path(figures or Path(cfg.paths.figures) / str(cfg.study.name))
    rows = pareto.knob_rows(analysis.load_kind(root / "grid", "airspace", verbose=False),
                            fr["grids"])
    summary = pareto.knob_summary(rows, fr["grids"])
    fronts = pareto.frontier(summary)
    cas_names = list(fr["grids"])
    dom = pd.concat([pareto.dominance(fronts, a, b) for a in cas_names for b in cas_names
                     if a != b], ignore_index=True)
    defaults = default_settings(fr["grids"])
    out = {"summary": summary, "frontier": fronts, "dominance": dom}
    tuned = None
    if (root / "tune").is_dir():
        choice = choose(cfg)
        tuned = pd.concat([pareto.reported(summary, c) for c in choice.values()],
                          ignore_index=True)
        out["tuned_choice"] = pd.concat(choice.values(), ignore_index=True)
        out["tuned"] = tuned
    lines = [("VICASMulti, the paper's weights", "vicas_multi", _knob_label(
                 {"mdp.reward.w_conflict": 50.0})),
             ("CorrectedClosest, the paper's table", fr["reference"]["cas"],
              _knob_label(fr["reference"]["setting"])),
             ("MVP, default", "mvp", _knob_label(defaults["mvp"]))]
    comp = []
    for title, cas, knob in lines:
        g = summary[(summary["cas"] == cas) & (summary["knob"] == knob)]
        comp += [dict(row=title, **r) for r in g.to_dict("records")]
    if tuned is not None:
        comp += [dict(row=f"{plotting.cas_label(r['cas'])}, tuned", **r)
                 for r in tuned.to_dict("records")]
    tt_root = root / "tuned_table" / "airspace"
    if tt_root.is_dir():
        tt = analysis.load_kind(tt_root, "airspace", verbose=False)
        tt = pareto.knob_summary(pareto.knob_rows(tt, {c: {"cas.w_c": []}
                                                      for c in fr["tuned_table_cas"]}),
                                 {c: {"cas.w_c": []} for c in fr["tuned_table_cas"]})
        comp += [dict(row=f"{plotting.cas_label(r['cas'])}, the tuned table", **r)
                 for r in tt.to_dict("records")]
    comparison = pd.DataFrame(comp)
    if not comparison.empty:
        comparison = comparison.sort_values(["rate", "row"], kind="stable")
    out["comparison"] = comparison
    for name in ("frontier", "dominance", "tuned", "comparison"):
        if name in out and not out[name].empty:
            plotting.save_table(out[name], f"frontier_{name}" if name != "frontier"
                                else "frontier", figures)
    plot_frontiers(summary, fronts, defaults, tuned, figures)
    return out


def plot_frontiers(summary, fronts, defaults: dict, tuned, figures) -> None:
    """One panel per rate: each CAS's frontier (mean +/- s.e.), its default setting (open
    circle), its tuned setting (star) and the paper's point (cross)."""
    import matplotlib.pyplot as plt

    from dac import paper, plotting

    plotting.setup_plots()
    rates = sorted(summary["rate"].unique())
    fig, axes = plt.subplots(1, len(rates), figsize=(4.2 * len(rates), 4.0), squeeze=False)
    ref = paper.performance_wide()
    for ax, rate in zip(axes[0], rates, strict=True):
        for cas in sorted(fronts["cas"].unique(), key=plotting.cas_sort_key):
            color = plotting.CAS_COLORS.get(cas, "0.4")
            f = fronts[(fronts["cas"] == cas) & (fronts["rate"] == rate)]
            ax.errorbar(f["route_len_norm"], f["nmac_paper"], xerr=f["route_len_norm_se"],
                        yerr=f["nmac_paper_se"], color=color, marker=".", lw=1.5,
                        label=plotting.cas_label(cas))
            d = summary[(summary["cas"] == cas) & (summary["rate"] == rate)
                        & (summary["knob"] == _knob_label(defaults[cas]))]
            ax.plot(d["route_len_norm"], d["nmac_paper"], "o", mfc="none", mec=color, ms=9)
            if tuned is not None:
                t = tuned[(tuned["cas"] == cas) & (tuned["rate"] == rate)]
                ax.plot(t["route_len_norm"], t["nmac_paper"], "*", color=color, ms=13,
                        mec="k", mew=0.5)
            p = ref[(ref["cas"] == cas) & (ref["rate"] == rate)]
            ax.plot(p["route_len_norm"], p["nmac_paper"], "x", color=color, ms=9, mew=2)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"rate {rate:g} flights/km²/h")
        ax.set_xlabel("route length (normalised)")
    axes[0][0].set_ylabel("NMAC per flight hour x 1e3 (paper metric)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    marks = [plt.Line2D([], [], ls="none", marker=m, color="0.3", mfc=f, ms=s)
             for m, f, s in (("o", "none", 8), ("*", "0.3", 11), ("x", "0.3", 8))]
    fig.legend(handles + marks, labels + ["default setting", "tuned (held-out seeds)",
                                          "paper"], loc="lower center",
               ncol=min(len(labels) + 3, 9), bbox_to_anchor=(0.5, -0.08), fontsize=9)
    plotting.save_figure(fig, "frontier", figures)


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
    timings, tuned_table_done = {}, False
    for rate in fr["rates"]:
        for stage, cmds in rate_commands(cfg, argv, rate).items():
            timings[f"{stage}_rate{rate:g}_s"] = round(run_stage(f"{stage} rate {rate:g}",
                                                                 cmds, 1), 1)
        if rate == fr["tuned_table_rate"] and not tuned_table_done:
            weights = tuned_weights(choose(cfg), rate)
            print(f"=== tuned table: {weights} (VICASMulti's choice at rate {rate:g})", flush=True)
            timings["tuned_table_s"] = round(run_stage(
                "tuned_table", [tuned_table_command(cfg, argv, weights)], 1), 1)
            tuned_table_done = True
    t0 = time.perf_counter()
    report(cfg)
    timings["analysis_s"] = round(time.perf_counter() - t0, 1)
    out = Path(cfg.paths.multirun) / str(cfg.study.name) / "timings.json"
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps({"plan": size, **timings}, indent=2))
    print(json.dumps(timings))
    return timings


if __name__ == "__main__":
    main(sys.argv[1:])
