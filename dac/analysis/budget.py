"""The verdict's symmetric rule: every CAS tuned to a budget on held-out seeds, read on the
reported seeds, compared with paired statistics (`experiment=verdict`, `python -m dac.frontier`).

The rule, written down before the run (conf/experiment/verdict.yaml holds the budgets):

* **Route budgets** (per rate, a fixed list of normalized route lengths b): for every CAS,
  over its whole knob space, the settings whose mean route length on the held-out (`tune`)
  seeds is at most b (a setting exactly at b is within it) are feasible; of these the one with
  the lowest mean NMAC rate on the held-out seeds is chosen (ties: the shorter route, then
  the setting's label). No feasible setting: the CAS is reported as such at that budget.
* **NMAC budgets** (the mirror, per rate a fixed list of NMAC rates c): the feasible settings
  are those with mean NMAC at most c on the held-out seeds; of these the shortest mean route
  (ties: the lower NMAC, then the label).
* The chosen setting is then **read on the reported seeds**: its mean (route budgets: NMAC;
  NMAC budgets: route) with a 95 % interval, networks as a random effect
  (`stats.mean_interval`).
* Per (rate, budget) the **best CAS** is also chosen on the held-out seeds (the lowest
  held-out objective among the CAS with a feasible setting; ties as above, then the CAS's
  name), so that nothing is chosen after seeing the reported seeds. Every other CAS's
  difference to it is read on the reported seeds, paired by traffic seed
  (`stats.paired_difference`, networks as a random effect, a t interval), and the calls of
  every comparison of the table (every rate, budget and direction) are adjusted together by
  Holm's method (`stats.holm`).

Every CAS gets the same rule, the same held-out seeds and the same budgets: nothing here
names a CAS. The functions are pure, over tidy run rows with the columns `cas`, `knob` (the
setting's label), `rate`, `seed`, `train_seed` (NaN for a CAS without networks),
`nmac_paper`, `route_len_norm` and `split` ('tune' or 'report'); `load_rows` builds them from
a verdict run's folders. tests/test_budget.py checks the rule against a brute force.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from dac.analysis import stats

X, Y = "route_len_norm", "nmac_paper"
SPLITS = ("tune", "report")
# direction -> (the column the budget limits, the column minimized within it)
DIRECTIONS = {"route": (X, Y), "nmac": (Y, X)}
KEYS = ["rate", "cas", "knob"]


def budgets_by_rate(spec, rates) -> dict:
    """{rate: [budgets]} from a list (the same budgets at every rate) or a mapping by rate
    (keys compared as numbers: a YAML mapping's keys may be ints or strings)."""
    if isinstance(spec, dict):
        by = {float(k): list(v) for k, v in spec.items()}
        missing = [r for r in rates if float(r) not in by]
        if missing:
            raise ValueError(f"budgets: no list for rate(s) {missing}")
        return {r: [float(b) for b in by[float(r)]] for r in rates}
    return {r: [float(b) for b in spec] for r in rates}


def setting_means(rows: pd.DataFrame, split: str, carry=()) -> pd.DataFrame:
    """Per (rate, cas, knob) of `split`: the grand mean of NMAC and route over its runs
    (networks x seeds), the runs, networks and seeds counted; `carry` columns (the knob
    values) taken from the setting's first row."""
    g = rows[rows["split"] == split]
    cols = [Y, X]
    out = g.groupby(KEYS, sort=True, dropna=False)[cols].mean()
    out["runs"] = g.groupby(KEYS, sort=True, dropna=False).size()
    out["seeds"] = g.groupby(KEYS, sort=True, dropna=False)["seed"].nunique()
    out = out.reset_index()
    for col in carry:
        first = g.groupby(KEYS, sort=True, dropna=False)[col].first().reset_index()
        out = out.merge(first, on=KEYS, how="left")
    return out


def _pick(g: pd.DataFrame, direction: str, budget: float):
    """The chosen row of one CAS's held-out means `g` within `budget`, or None."""
    limit, objective = DIRECTIONS[direction]
    ok = g[g[limit] <= budget]
    if ok.empty:
        return None
    return ok.sort_values([objective, limit, "knob"], kind="stable").iloc[0]


def choose(rows: pd.DataFrame, budgets: dict, carry=()) -> pd.DataFrame:
    """The rule on the held-out seeds: per (direction, rate, budget, cas), the chosen setting
    (`knob`, and the `carry` columns) and its held-out means (`tune_nmac`, `tune_route`);
    `status` 'chosen' or 'no setting within the budget'. `budgets`: {direction: {rate:
    [budgets]}} with direction 'route' or 'nmac'. Every CAS with held-out rows at a rate is
    tuned, by the same rule."""
    means = setting_means(rows, "tune", carry)
    out = []
    for direction, per_rate in budgets.items():
        if direction not in DIRECTIONS:
            raise ValueError(f"unknown budget direction {direction!r}; valid: "
                             f"{', '.join(DIRECTIONS)}")
        for rate, values in per_rate.items():
            at = means[means["rate"] == rate]
            for budget in values:
                for cas, g in at.groupby("cas", sort=True):
                    rec = {"direction": direction, "rate": rate, "budget": float(budget),
                           "cas": cas, "settings_tried": len(g)}
                    pick = _pick(g, direction, float(budget))
                    if pick is None:
                        rec.update(status="no setting within the budget", knob=None,
                                   tune_nmac=math.nan, tune_route=math.nan)
                        rec.update({c: math.nan for c in carry})
                    else:
                        rec.update(status="chosen", knob=pick["knob"], tune_nmac=pick[Y],
                                   tune_route=pick[X])
                        rec.update({c: pick[c] for c in carry})
                    out.append(rec)
    return pd.DataFrame(out)


def runs_grid(rows: pd.DataFrame, col: str) -> pd.DataFrame:
    """One setting's runs of `col` as a (networks x seeds) frame (index train_seed, columns
    seed); a CAS without networks is one row. Networks missing a seed are left out."""
    g = rows.copy()
    g["net"] = g["train_seed"].fillna(-1) if "train_seed" in g else -1
    grid = g.pivot_table(index="net", columns="seed", values=col, aggfunc="mean")
    return grid.dropna(axis=0, how="any").sort_index(axis=1)


def grid_interval(grid: pd.DataFrame) -> tuple[float, float, float]:
    """Mean and 95 % interval of a (networks x seeds) grid (`stats.mean_interval`); the
    mean alone (NaN bounds) with fewer than 2 seeds."""
    if grid.shape[1] < 2 or grid.shape[0] == 0:
        return (float(grid.to_numpy().mean()) if grid.size else math.nan, math.nan, math.nan)
    return stats.mean_interval(grid.to_numpy())


def read(rows: pd.DataFrame, choices: pd.DataFrame) -> pd.DataFrame:
    """`choices` with each chosen setting read on the reported seeds: NMAC and route means
    with 95 % intervals (networks a random effect), its networks and seeds, and
    `within_on_report` (the budget held in the reported means too); a chosen setting without
    reported rows gets status 'not flown on the reported seeds'."""
    report = rows[rows["split"] == "report"]
    out = []
    for _, c in choices.iterrows():
        rec = c.to_dict()
        for col in (Y, X):
            rec.update({col: math.nan, f"{col}_lo": math.nan, f"{col}_hi": math.nan})
        rec.update(networks=0, seeds=0, within_on_report=None)
        if c["status"] == "chosen":
            g = report[(report["rate"] == c["rate"]) & (report["cas"] == c["cas"])
                       & (report["knob"] == c["knob"])]
            if g.empty:
                rec["status"] = "not flown on the reported seeds"
            else:
                for col in (Y, X):
                    grid = runs_grid(g, col)
                    rec[col], rec[f"{col}_lo"], rec[f"{col}_hi"] = grid_interval(grid)
                rec["networks"], rec["seeds"] = grid.shape
                limit = DIRECTIONS[c["direction"]][0]
                rec["within_on_report"] = bool(rec[limit] <= c["budget"])
        out.append(rec)
    return pd.DataFrame(out)


def best_on_tune(group: pd.DataFrame, direction: str):
    """The best CAS of one (direction, rate, budget) group of `choose`'s rows, judged on the
    held-out means: the lowest objective (ties: the lower limited axis, then the name)."""
    limit, objective = DIRECTIONS[direction]
    tune_col = {Y: "tune_nmac", X: "tune_route"}
    ok = group[group["knob"].notna()]      # chosen on the held-out seeds, flown or not
    if ok.empty:
        return None
    return ok.sort_values([tune_col[objective], tune_col[limit], "cas"],
                          kind="stable").iloc[0]["cas"]


def compare(rows: pd.DataFrame, table: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
    """`table` (from `read`) with, per (direction, rate, budget), the `best` CAS (chosen on
    the held-out seeds, `best_on_tune`), each other CAS's paired difference to it on the
    reported seeds (`diff` = other - best of the objective: NMAC for route budgets, route
    for NMAC budgets; `diff_lo`, `diff_hi`, `p`), the Holm-adjusted p value over every
    comparison of the table (`p_holm`) and the `call`."""
    report = rows[rows["split"] == "report"]
    table = table.copy()
    for col in ("best", "call"):
        table[col] = ""
    for col in ("diff", "diff_lo", "diff_hi", "p", "p_holm"):
        table[col] = math.nan
    table["lowest_on_report"] = False

    def runs(r, col):
        g = report[(report["rate"] == r["rate"]) & (report["cas"] == r["cas"])
                   & (report["knob"] == r["knob"])]
        return runs_grid(g, col)

    for (direction, _rate, _budget), group in table.groupby(["direction", "rate", "budget"],
                                                             sort=False):
        objective = DIRECTIONS[direction][1]
        best = best_on_tune(group, direction)
        if best is None:
            continue
        table.loc[group.index, "best"] = best
        flown = group[group["status"] == "chosen"]
        if len(flown):
            table.loc[flown[objective].idxmin(), "lowest_on_report"] = True
        base = group[group["cas"] == best].iloc[0]
        if base["status"] != "chosen":
            table.loc[flown.index, "call"] = "best not flown on the reported seeds"
            continue
        b = runs(base, objective)
        for i, r in flown.iterrows():
            if r["cas"] == best:
                continue
            a = runs(r, objective)
            seeds = sorted(set(a.columns) & set(b.columns))
            if len(seeds) < 2:
                table.loc[i, "call"] = "fewer than 2 paired seeds"
                continue
            c = stats.paired_difference(a[seeds].to_numpy(), b[seeds].to_numpy())
            table.loc[i, ["diff", "diff_lo", "diff_hi", "p"]] = [c.diff, c.lo, c.hi, c.p]
    tested = table["p"].notna()
    if tested.any():
        reject, adjusted = stats.holm(table.loc[tested, "p"].to_numpy(), alpha)
        table.loc[tested, "p_holm"] = adjusted
        calls = []
        for (_, r), rej in zip(table[tested].iterrows(), reject, strict=True):
            if not rej:
                calls.append("no significant difference")
            elif r["diff"] > 0:
                calls.append(f"{r['best']} lower")
            else:
                calls.append(f"{r['cas']} lower")
        table.loc[tested, "call"] = calls
    table.loc[table["cas"] == table["best"], "call"] = "best (held-out seeds)"
    return table


def verdict(rows: pd.DataFrame, budgets: dict, carry=(), alpha: float = 0.05) -> pd.DataFrame:
    """The budget table: `choose` on the held-out seeds, `read` on the reported ones,
    `compare` with Holm's adjustment over every comparison."""
    bad = set(rows["split"]) - set(SPLITS)
    if bad:
        raise ValueError(f"split must be one of {SPLITS}, got {sorted(bad)}")
    return compare(rows, read(rows, choose(rows, budgets, carry)), alpha)


def read_settings(rows: pd.DataFrame, settings: dict) -> pd.DataFrame:
    """Fixed settings ({cas: knob label}, e.g. the paper's) read on the reported seeds, per
    rate: NMAC and route with 95 % intervals."""
    report = rows[rows["split"] == "report"]
    out = []
    for cas, knob in settings.items():
        for rate, g in report[(report["cas"] == cas) & (report["knob"] == knob)].groupby(
                "rate", sort=True):
            rec = {"rate": rate, "cas": cas, "knob": knob}
            for col in (Y, X):
                grid = runs_grid(g, col)
                rec[col], rec[f"{col}_lo"], rec[f"{col}_hi"] = grid_interval(grid)
            rec["networks"], rec["seeds"] = grid.shape
            out.append(rec)
    return pd.DataFrame(out)


# ---------------------------------------------------------------- the experiment's report --

def load_rows(root, grids: dict) -> pd.DataFrame:
    """Tidy run rows of a verdict run (`root`: <paths.multirun>/<study.name>): its `tune`
    and `report` sweeps, with the knob columns and `knob` label of `pareto.knob_rows`."""
    from pathlib import Path

    from dac.analysis import pareto
    from dac.analysis import summary as analysis

    frames = []
    for split in SPLITS:
        folder = Path(root) / split
        if not folder.is_dir():
            continue
        df = analysis.load_kind(folder, "airspace", verbose=False)
        if df.empty:
            continue
        df = pareto.knob_rows(df, grids)
        df["split"] = split
        if "train_seed" not in df:
            df["train_seed"] = np.nan
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def ci_text(m, lo, hi, spec: str) -> str:
    """A mean and its interval in words (`2.46 [2.41, 2.51]` with spec `.3g`): the mean alone
    without an interval, '' without a mean."""
    if pd.isna(m):
        return ""
    if pd.isna(lo):
        return format(m, spec)
    return f"{m:{spec}} [{lo:{spec}}, {hi:{spec}}]"


def budgets(vd: dict, rates) -> dict:
    """{direction: {rate: [budgets]}} of a verdict's settings `vd` (its `route_budgets` and
    `nmac_budgets`) at `rates`."""
    return {"route": budgets_by_rate(vd["route_budgets"], rates),
            "nmac": budgets_by_rate(vd["nmac_budgets"], rates)}


def table_view(table: pd.DataFrame) -> pd.DataFrame:
    """The budget table as printed: one row per (direction, rate, budget, cas), each value
    with its interval in words."""
    out = pd.DataFrame({
        "direction": table["direction"], "rate": table["rate"], "budget": table["budget"],
        "cas": table["cas"], "setting": table["knob"].fillna(""), "status": table["status"],
        "NMAC [95% CI]": [ci_text(r[Y], r[f"{Y}_lo"], r[f"{Y}_hi"], ".3g")
                          for _, r in table.iterrows()],
        "route [95% CI]": [ci_text(r[X], r[f"{X}_lo"], r[f"{X}_hi"], ".4g")
                           for _, r in table.iterrows()],
        "n": [f"{int(n)}x{int(s)}" if n else "" for n, s in zip(table["networks"],
                                                                table["seeds"], strict=True)],
        "best": table["best"],
        "diff to best [95% CI]": [ci_text(r["diff"], r["diff_lo"], r["diff_hi"], ".3g")
                                  for _, r in table.iterrows()],
        "p (Holm)": table["p_holm"], "call": table["call"]})
    return out


def figure_points(table: pd.DataFrame, paper_rows=None) -> pd.DataFrame:
    """The numbers `draw` plots, one row each: `kind` 'chosen' (a CAS's chosen setting at a
    route budget, its reported NMAC and 95 % interval), 'paper' (the paper's published point,
    dac.core.paper) and 'paper setting' (the paper's setting as flown here, `paper_rows`)."""
    from dac.core import paper

    t = table[(table["direction"] == "route") & (table["status"] == "chosen")]
    rates = list(dict.fromkeys(table.loc[table["direction"] == "route", "rate"]))
    cols = ["kind", "rate", "cas", "budget", X, Y, f"{Y}_lo", f"{Y}_hi"]
    parts = [t.assign(kind="chosen")[cols]]
    ref = paper.performance_wide()
    ref = ref[ref["rate"].isin(rates) & ref["cas"].isin(t["cas"].unique())]
    parts.append(ref.assign(kind="paper", budget=math.nan, **{f"{Y}_lo": math.nan,
                                                              f"{Y}_hi": math.nan})[cols])
    if paper_rows is not None and len(paper_rows):
        q = paper_rows[paper_rows["rate"].isin(rates)]
        parts.append(q.assign(kind="paper setting", budget=math.nan)[cols])
    out = pd.concat([p for p in parts if len(p)], ignore_index=True)
    out["rate"] = out["rate"].astype(float)
    return out.sort_values(["kind", "rate", "cas", "budget"], kind="stable",
                           ignore_index=True)


def draw(points: pd.DataFrame):
    """NMAC against the route budget, one panel per rate, from `figure_points`: per CAS its
    chosen settings' reported NMAC (a curve over the budgets with feasible settings) and its
    95 % band; the paper's points as crosses at their route, the paper's settings as flown
    here as squares; log NMAC axis. Returns the figure."""
    import matplotlib.pyplot as plt

    from dac.analysis import plotting

    chosen = points[points["kind"] == "chosen"]
    rates = sorted(chosen["rate"].unique())
    if not rates:
        raise ValueError("no chosen setting was read on the reported seeds")
    fig, axes = plt.subplots(1, len(rates), figsize=(4.2 * len(rates), 4.2), squeeze=False)
    for ax, rate in zip(axes[0], rates, strict=True):
        at = points[points["rate"] == rate]
        ch = at[at["kind"] == "chosen"]
        # a band's lower end below a third of the panel's lowest mean (an interval reaching
        # 0 or below: few seeds) is drawn at that floor; the table holds the interval itself
        floor = float(ch[Y][ch[Y] > 0].min()) / 3 if (ch[Y] > 0).any() else 1e-3
        # the axis spans the budgets (and paper points up to 0.2 beyond the last); a paper
        # point farther out is drawn at the right edge with its route written beside it
        left = float(min(ch["budget"].min(), at[X].min())) - 0.03
        right = float(max(ch["budget"].max(), min(at[X].max(), ch["budget"].max() + 0.2)))
        for cas in sorted(ch["cas"].unique(), key=plotting.cas_sort_key):
            g = ch[ch["cas"] == cas].sort_values("budget")
            color = plotting.cas_color(cas)
            ax.plot(g["budget"], g[Y], marker="o", color=color, lw=1.5,
                    label=plotting.cas_label(cas))
            band = g[g[f"{Y}_lo"].notna()]
            ax.fill_between(band["budget"], band[f"{Y}_lo"].clip(lower=floor),
                            band[f"{Y}_hi"], color=color, alpha=0.18, lw=0)
            for kind, style in (("paper", dict(marker="x", color=color, ms=9, mew=2)),
                                ("paper setting", dict(marker="s", mfc="none", mec=color,
                                                       ms=8, mew=1.5))):
                q = at[(at["kind"] == kind) & (at["cas"] == cas)]
                inside = q[X] <= right
                ax.plot(q.loc[inside, X], q.loc[inside, Y], ls="none", **style)
                for _, far in q[~inside].iterrows():   # beyond the budgets: at the edge
                    ax.plot([right], [far[Y]], ls="none", **style)
                    ax.annotate(f"route {far[X]:.2f} →", (right, far[Y]), xytext=(-4, 6),
                                textcoords="offset points", ha="right", fontsize=7,
                                color=color)
        ax.set_xlim(left, right + 0.03)
        plotting.log_nmac_axis(ax)
        ax.set_title(f"rate {rate:g} flights / km²-h")
        ax.set_xlabel("route budget (normalized route length)")
    axes[0][0].set_ylabel("NMAC / flight hour (×10⁻³), reported seeds")
    handles, labels = axes[0][0].get_legend_handles_labels()
    for ax in axes[0][1:]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    marks = [plt.Line2D([], [], ls="none", marker="x", color="0.3", ms=9, mew=2),
             plt.Line2D([], [], ls="none", marker="s", mfc="none", mec="0.3", ms=8)]
    fig.legend(handles + marks, labels + ["paper (published)", "paper's setting, flown here"],
               loc="upper center", ncol=min(len(labels) + 2, 8), bbox_to_anchor=(0.5, 0.0),
               fontsize=9)
    return fig


def plot(table: pd.DataFrame, figures, name: str = "verdict", paper_rows=None) -> None:
    """The budget figure (`draw`) of `table` saved as `<figures>/<name>.png`/`.pdf`."""
    from dac.analysis import plotting

    if not (table["direction"] == "route").any():
        return
    plotting.setup_plots()
    plotting.save_figure(draw(figure_points(table, paper_rows)), name, figures)


def budget_table(rows: pd.DataFrame, vd: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The budget table (`verdict`, sorted: route budgets first, rates in the run's order)
    and the paper's settings read on the reported seeds (`read_settings`) of a verdict run's
    rows (`load_rows`, or the committed ones) and its settings `vd` (verdict.json)."""
    from dac.analysis import pareto

    table = verdict(rows, budgets(vd, vd["rates"]), pareto.knob_columns(vd["grids"]))
    order = {float(r): i for i, r in enumerate(vd["rates"])}
    table = table.sort_values(["direction", "rate", "budget", "cas"], kind="stable",
                              key=lambda c: c.map(order) if c.name == "rate" else c,
                              ascending=[False, True, True, True]).reset_index(drop=True)
    paper_rows = read_settings(rows, {c: pareto.setting_label(s)
                                      for c, s in vd.get("paper_settings", {}).items()})
    return table, paper_rows


def report(root, figures=None) -> dict[str, pd.DataFrame]:
    """The budget table, the paper's settings and the figure of a verdict run (`root`:
    <paths.multirun>/<study.name>, whose verdict.json records the run's settings); tables
    `verdict_budget` (the view; `verdict_budget_full.csv` every column) and
    `verdict_paper_settings` (CSV + Markdown) and the figure `verdict_budget` into `figures`."""
    import json
    from pathlib import Path

    from dac.analysis import plotting

    path = Path(root) / "verdict.json"
    if not path.exists():
        raise FileNotFoundError(f"{path}: not a verdict run's folder (run: python -m "
                                "dac.frontier experiment=verdict)")
    vd = json.loads(path.read_text())
    table, paper_rows = budget_table(load_rows(root, vd["grids"]), vd)
    out = {"table": table, "paper_settings": paper_rows}
    if figures is not None:
        figures = Path(figures)
        plotting.save_table(table_view(table), "verdict_budget", figures)
        figures.mkdir(parents=True, exist_ok=True)
        table.to_csv(figures / "verdict_budget_full.csv", index=False)
        if len(paper_rows):
            plotting.save_table(paper_rows, "verdict_paper_settings", figures)
        plot(table, figures, "verdict_budget", paper_rows)
    return out
