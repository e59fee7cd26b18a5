"""Safety-efficiency frontiers of CAS knob grids, dominance between frontiers, and the
tuned-baseline rule (`experiment=frontier`, `python -m dac.frontier`).

Each CAS has a knob that trades NMAC rate against route length (the table CAS: the reward's
w_conflict at fixed w_rho; the corrected CAS: the evaluation weight cas.w_c; MVP: look-ahead
x protected-zone margin). A grid over the knob flown on the same traffic gives, per take-off
rate, a cloud of (route length, NMAC rate) points; its non-dominated points are the CAS's
attainable frontier. Lower is better on both axes.

    rows = knob_rows(analysis.load_kind(ROOT, "airspace"), grids)
    summary = knob_summary(rows, grids)               # mean +/- s.e. over seeds per setting
    fronts = frontier(summary)                   # the non-dominated settings per CAS, rate
    dominance(fronts, "corrected_closest", "vicas_multi")

The tuned baselines are chosen on held-out traffic seeds by `choose_tuned` (the rule is
fixed before the run, in conf/experiment/frontier.yaml, and stated in the README) and then
reported on the reported seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from dac.analysis.summary import pareto_mask
from dac.sim.metrics import mean_se

X, Y = "route_len_norm", "nmac_paper"     # the frontier's axes: route length, NMAC rate
GROUP = ("mode", "cas", "rate")          # one frontier per group


def knob_name(key: str) -> str:
    """Short column name of a knob's dotted key (`mdp.reward.w_conflict` -> `w_conflict`)."""
    return key.rsplit(".", 1)[-1]


def _token_value(overrides: str, key: str):
    for tok in str(overrides or "").split():
        k, _, v = tok.partition("=")
        if k.lstrip("+~") == key:
            try:
                return float(v)
            except ValueError:
                return v
    return None


def knob_rows(df: pd.DataFrame, grids: dict) -> pd.DataFrame:
    """Rows of the CAS in `grids` ({cas: {dotted key: [values]}}) with one numeric column per
    knob of their CAS (read from the row's overrides; NaN where a knob was not set) and a
    `knob` column naming the setting (`w_conflict=50`), so settings group apart."""
    df = df[df["cas"].isin(list(grids))].copy()
    if "mode" not in df:
        df["mode"] = "default"
    for col in knob_columns(grids):
        df[col] = np.nan
    for cas, grid in grids.items():
        for key in grid:
            col = knob_name(key)
            mine = df["cas"] == cas
            df.loc[mine, col] = [_token_value(o, key) for o in df.loc[mine, "overrides"]]
    df["knob"] = [
        " ".join(f"{knob_name(k)}={row[knob_name(k)]:g}" for k in grids[row["cas"]]
                 if not pd.isna(row[knob_name(k)]))
        for _, row in df.iterrows()]
    return df


def knob_columns(grids: dict) -> list[str]:
    """The knob columns `knob_rows` adds for `grids`, in grid order."""
    return list(dict.fromkeys(knob_name(k) for grid in grids.values() for k in grid))


def knob_summary(rows: pd.DataFrame, grids: dict) -> pd.DataFrame:
    """Mean and s.e. over traffic seeds (and networks) of the NMAC rate and route length per
    (mode, cas, rate, knob setting); `n` is the number of runs pooled."""
    out = []
    for keys, g in rows.groupby([*GROUP, "knob"], sort=False, dropna=False):
        rec = dict(zip([*GROUP, "knob"], keys, strict=True))
        for col in knob_columns(grids):
            rec[col] = g[col].iloc[0]
        rec[Y], rec[f"{Y}_se"] = mean_se(g[Y])
        rec[X], rec[f"{X}_se"] = mean_se(g[X])
        rec["n"] = len(g)
        out.append(rec)
    return pd.DataFrame(out)


def frontier(summary: pd.DataFrame) -> pd.DataFrame:
    """The non-dominated settings (in mean route length and mean NMAC rate) of every
    (mode, cas, rate), sorted by route length."""
    keep = []
    for _, g in summary.groupby(list(GROUP), sort=False):
        mask = pareto_mask(g[X], g[Y])
        keep.append(g[mask].sort_values([X, Y]))
    return pd.concat(keep, ignore_index=True) if keep else summary.iloc[:0]


def _z(better: float, worse: float, se_a: float, se_b: float) -> float:
    """z-score of `worse - better` with independent standard errors: NaN where an s.e. is
    unknown (a single run), inf when both are 0 and the gap is positive."""
    if pd.isna(se_a) or pd.isna(se_b):
        return math.nan
    gap = worse - better
    se = math.hypot(se_a, se_b)
    if se == 0.0:
        return math.inf if gap > 0 else 0.0
    return gap / se


# a gap counts when it is at least this many pooled standard errors (the comparison table's
# verdict against the tuned baseline)
Z_CLEAR = 2.0


def versus(row: dict, base: dict) -> dict:
    """How `row` (a comparison point: means and s.e.) stands against `base` (the tuned
    baseline at the same rate and mode): `z_nmac` (> 0: `row` is safer), `z_route` (> 0:
    `row`'s route is shorter), each its gap over the pooled s.e., and `versus` in words, a
    gap counting when |z| >= Z_CLEAR: "dominates", "dominated", "safer, longer",
    "shorter, less safe", "as safe, shorter", "as short, safer", "as safe, longer",
    "as short, less safe" or "no clear difference"."""
    z_nmac = _z(row[Y], base[Y], row[f"{Y}_se"], base[f"{Y}_se"])
    z_route = _z(row[X], base[X], row[f"{X}_se"], base[f"{X}_se"])
    if math.isnan(z_nmac) or math.isnan(z_route):
        return {"z_nmac": z_nmac, "z_route": z_route, "versus": ""}
    sign = [0 if abs(z) < Z_CLEAR else (1 if z > 0 else -1) for z in (z_nmac, z_route)]
    words = {(1, 1): "dominates", (-1, -1): "dominated", (1, -1): "safer, longer",
             (-1, 1): "shorter, less safe", (0, 1): "as safe, shorter",
             (1, 0): "as short, safer", (0, -1): "as safe, longer",
             (-1, 0): "as short, less safe", (0, 0): "no clear difference"}
    return {"z_nmac": z_nmac, "z_route": z_route, "versus": words[tuple(sign)]}


def against_tuned(comparison: pd.DataFrame, base_cas: str = "vicas_multi") -> pd.DataFrame:
    """`comparison` with `versus`'s columns for every row against the tuned `base_cas` of its
    rate and mode (blank where that rate has no tuned row, and on the tuned row itself)."""
    if comparison.empty or "rule" not in comparison:
        return comparison
    tuned = comparison["row"].str.endswith(", tuned") & (comparison["cas"] == base_cas)
    out = []
    for _, r in comparison.iterrows():
        base = comparison[tuned & (comparison["mode"] == r["mode"])
                          & (comparison["rate"] == r["rate"])]
        if base.empty or (tuned[r.name]):
            out.append({"z_nmac": math.nan, "z_route": math.nan, "versus": ""})
        else:
            out.append(versus(r.to_dict(), base.iloc[0].to_dict()))
    return pd.concat([comparison, pd.DataFrame(out, index=comparison.index)], axis=1)


def _dominating(points: pd.DataFrame, q) -> tuple[pd.DataFrame, np.ndarray]:
    """The rows of `points` that weakly dominate point `q` in the means, and each one's
    evidence: the larger of its two z-scores (NMAC and route gaps over their pooled s.e.;
    NaN where an s.e. is unknown)."""
    dom = points[(points[X] <= q[X]) & (points[Y] <= q[Y])]
    zs = np.array([max(_z(p[Y], q[Y], p[f"{Y}_se"], q[f"{Y}_se"]),
                       _z(p[X], q[X], p[f"{X}_se"], q[f"{X}_se"]))
                   for _, p in dom.iterrows()])
    return dom, zs


def against_frontier(comparison: pd.DataFrame, fronts: pd.DataFrame,
                     base_cas: str = "vicas_multi") -> pd.DataFrame:
    """`comparison` with `frontier_versus`: for each row of another CAS, where it stands
    against `base_cas`'s whole frontier at its rate and mode (in the means): "dominated by
    <knob> (z ...)" (of the frontier points that dominate it, the one with the strongest
    evidence, the larger of its two z-scores as in `dominance`), or "not dominated,
    dominates N of M" (the frontier points the row weakly dominates)."""
    if comparison.empty:
        return comparison
    words = []
    for _, r in comparison.iterrows():
        f = fronts[(fronts["cas"] == base_cas) & (fronts["mode"] == r["mode"])
                   & (fronts["rate"] == r["rate"])]
        if r["cas"] == base_cas or f.empty:
            words.append("")
            continue
        dom, zs = _dominating(f, r)
        if dom.empty:
            n = int(((f[X] >= r[X]) & (f[Y] >= r[Y])).sum())
            words.append(f"not dominated, dominates {n} of {len(f)}")
            continue
        best = int(np.nanargmax(zs)) if not np.isnan(zs).all() else 0
        words.append(f"dominated by {dom.iloc[best]['knob']} (z {zs[best]:.1f})")
    return comparison.assign(frontier_versus=words)


def dominance(fronts: pd.DataFrame, a: str, b: str, mode: str = "default") -> pd.DataFrame:
    """Per rate: does CAS `a`'s frontier dominate CAS `b`'s?

    `a` dominates `b` when every point of `b`'s frontier is weakly dominated in the means by
    a point of `a`'s (route_a <= route_b and nmac_a <= nmac_b). For each point of `b` the
    dominating point with the strongest evidence is taken; its evidence is the larger of the
    two z-scores (NMAC and route gaps over their pooled s.e.). `z` is the weakest of these over
    `b`'s points (the frontier-level evidence; NaN when some point is not dominated or an s.e.
    is unknown, as with a single seed), and `covered` the number of `b`'s points dominated,
    of `n_b`.
    """
    rows = []
    fa = fronts[(fronts["cas"] == a) & (fronts["mode"] == mode)]
    fb = fronts[(fronts["cas"] == b) & (fronts["mode"] == mode)]
    for rate in sorted(set(fa["rate"]) & set(fb["rate"])):
        pa, pb = fa[fa["rate"] == rate], fb[fb["rate"] == rate]
        covered, evidence = 0, []
        for _, q in pb.iterrows():
            dom, zs = _dominating(pa, q)
            if dom.empty:
                continue
            covered += 1
            evidence.append(math.nan if np.isnan(zs).any() else float(zs.max()))
        full = covered == len(pb) and len(pb) > 0
        weakest = math.nan if not full or np.isnan(evidence).any() else float(min(evidence))
        rows.append({"mode": mode, "rate": rate, "a": a, "b": b, "dominates": full,
                     "covered": covered, "n_b": len(pb), "z": weakest})
    return pd.DataFrame(rows)


def choose_tuned(tune: pd.DataFrame, cas: str, reference: pd.DataFrame) -> pd.DataFrame:
    """The tuned setting of `cas` per (mode, rate), chosen on held-out seeds by the rule fixed
    before the run: among the settings whose mean route length is at most the reference's
    (`reference`: one row per (mode, rate) with `route_len_norm`, flown on the same seeds),
    the lowest mean NMAC rate (ties: the shorter route, then the grid order); where none
    qualifies, the shortest route. `rule` says which branch chose each row."""
    out = []
    ref = reference.set_index(["mode", "rate"])[X]
    for (mode, rate), g in tune[tune["cas"] == cas].groupby(["mode", "rate"], sort=True):
        limit = ref.get((mode, rate), math.nan)
        ok = g[g[X] <= limit]
        if len(ok):
            row = ok.sort_values([Y, X], kind="stable").iloc[0].copy()
            row["rule"] = "lowest NMAC with route <= reference"
        else:
            row = g.sort_values([X, Y], kind="stable").iloc[0].copy()
            row["rule"] = "no setting within the reference route: shortest route"
        row["reference_route"] = limit
        out.append(row)
    return pd.DataFrame(out).reset_index(drop=True)


def reported(summary: pd.DataFrame, choice: pd.DataFrame) -> pd.DataFrame:
    """The rows of `summary` (reported seeds) at the settings chosen in `choice` (held-out
    seeds), matched on (mode, cas, rate, knob)."""
    keys = [*GROUP, "knob"]
    picked = choice[keys + ["rule"]]
    return summary.merge(picked, on=keys, how="inner")


# ---------------------------------------------------------------- the experiment's report --

def load_settings(root) -> dict:
    """The settings a frontier run recorded (`<root>/frontier.json`, by dac.frontier)."""
    import json
    from pathlib import Path

    path = Path(root) / "frontier.json"
    if not path.exists():
        raise FileNotFoundError(f"{path}: not a frontier run's folder (run: python -m "
                                "dac.frontier experiment=frontier)")
    return json.loads(path.read_text())


def setting_label(setting: dict) -> str:
    """The `knob` label of a setting ({dotted key: value}), as `knob_rows` writes it."""
    return " ".join(f"{knob_name(k)}={v:g}" for k, v in setting.items())


def choose(root) -> dict[str, pd.DataFrame]:
    """The tuned setting of each tuned CAS per (mode, rate), from the run's tune sweep."""
    from pathlib import Path

    from dac.analysis import summary as analysis

    fr = load_settings(root)
    rows = knob_rows(analysis.load_kind(Path(root) / "tune", "airspace", verbose=False),
                     fr["grids"])
    tune = knob_summary(rows, fr["grids"])
    ref = tune[(tune["cas"] == fr["reference"]["cas"])
               & (tune["knob"] == setting_label(fr["reference"]["setting"]))]
    return {c: choose_tuned(tune, c, ref) for c in fr["tuned"]}


def report(root, figures=None) -> dict[str, pd.DataFrame]:
    """Frontiers, dominance between every two CAS, the tuned choice and the comparison table
    of a frontier run (`root`: <paths.multirun>/<study.name>); tables (CSV + Markdown) and the
    figure `frontier` into `figures` when given. Parts not run yet are left out."""
    from pathlib import Path

    from dac.analysis import plotting
    from dac.analysis import summary as analysis

    root = Path(root)
    fr = load_settings(root)
    rows = knob_rows(analysis.load_kind(root / "grid", "airspace", verbose=False),
                     fr["grids"])
    summary = knob_summary(rows, fr["grids"])
    fronts = frontier(summary)
    names = [c for c in fr["grids"] if c in set(fronts["cas"])]
    dom = [dominance(fronts, a, b) for a in names for b in names if a != b]
    out = {"summary": summary, "frontier": fronts,
           "dominance": pd.concat(dom, ignore_index=True) if dom else pd.DataFrame()}
    tuned = None
    if (root / "tune").is_dir():
        choice = choose(root)
        out["tuned_choice"] = pd.concat(choice.values(), ignore_index=True)
        tuned = pd.concat([reported(summary, c) for c in choice.values()], ignore_index=True)
        out["tuned"] = tuned
    lines = [("VICASMulti, the paper's weights", "vicas_multi",
              setting_label(fr["defaults"].get("vicas_multi", {}))),
             (f"{plotting.cas_label(fr['reference']['cas'])}, the paper's table",
              fr["reference"]["cas"], setting_label(fr["reference"]["setting"])),
             ("MVP, default", "mvp", setting_label(fr["defaults"].get("mvp", {})))]
    # our mode from the grid; the CASIM mode from the casim sweep (the same settings flown
    # with the authors' simulator behaviours), where it was run
    summaries = [summary]
    if (root / "casim").is_dir():
        summaries.append(knob_summary(knob_rows(analysis.load_kind(
            root / "casim", "airspace", verbose=False), fr["grids"]), fr["grids"]))
    comp = []
    for s in summaries:
        for title, cas, knob in lines:
            g = s[(s["cas"] == cas) & (s["knob"] == knob)]
            comp += [{"row": title, **r} for r in g.to_dict("records")]
        if tuned is not None:
            picked = tuned[["cas", "rate", "knob", "rule"]]
            comp += [{"row": f"{plotting.cas_label(r['cas'])}, tuned", **r}
                     for r in s.merge(picked, on=["cas", "rate", "knob"]).to_dict("records")]
    tt_root = root / "tuned_table" / "airspace"
    tt = None
    if tt_root.is_dir():
        tt_grids = {c: {"cas.w_c": []} for c in fr["tuned_table_cas"]}
        tt = knob_summary(knob_rows(analysis.load_kind(tt_root, "airspace", verbose=False),
                                    tt_grids), tt_grids)
        comp += [{"row": f"{plotting.cas_label(r['cas'])}, the tuned table", **r}
                 for r in tt.to_dict("records")]
    comparison = pd.DataFrame(comp)
    if not comparison.empty:   # our mode first, then the CASIM mode; by rate within each
        comparison = comparison.sort_values(["mode", "rate"], kind="stable",
                                            key=lambda c: c != "default" if c.name == "mode"
                                            else c)
    out["comparison"] = against_frontier(against_tuned(comparison), fronts)
    if figures is not None:
        for name in ("frontier", "dominance", "tuned", "comparison"):
            if name in out and not out[name].empty:
                plotting.save_table(out[name], "frontier" if name == "frontier"
                                    else f"frontier_{name}", figures)
        plot_frontiers(summary, fronts, fr["defaults"], tuned, figures, tuned_table=tt)
    return out


def plot_frontiers(summary, fronts, defaults: dict, tuned, figures, tuned_table=None) -> None:
    """`frontier_figure` saved as `<figures>/frontier.png` and `.pdf`."""
    from dac.analysis import plotting

    plotting.setup_plots()
    fig = frontier_figure(summary, fronts, defaults, tuned, tuned_table)
    plotting.save_figure(fig, "frontier", figures)


def frontier_rates(*frames) -> list[float]:
    """Every take-off rate present in any of `frames` (None or empty ones skipped), sorted:
    the frontier figure's panels."""
    rates = set()
    for f in frames:
        if f is not None and len(f) and "rate" in f:
            rates |= {float(r) for r in f["rate"].dropna().unique()}
    return sorted(rates)


def frontier_figure(summary, fronts, defaults: dict, tuned=None, tuned_table=None):
    """One panel per take-off rate present in any of the frames: each CAS's frontier
    (mean +/- s.e.), its default setting (open circle), its tuned setting (star), the paper's
    point (cross) and, where given, the corrected CAS retrained on the tuned table
    (`tuned_table`: a knob summary; diamond); log axes. Returns the figure."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from dac.analysis import plotting
    from dac.core import paper

    rates = frontier_rates(summary, fronts, tuned, tuned_table)
    if not rates:
        raise ValueError("frontier figure: no rate in the summary, frontier or tuned rows")
    fig = Figure(figsize=(4.2 * len(rates), 4.2))
    axes = fig.subplots(1, len(rates), squeeze=False)
    ref = paper.performance_wide()
    for ax, rate in zip(axes[0], rates, strict=True):
        for cas in sorted(fronts["cas"].unique(), key=plotting.cas_sort_key):
            color = plotting.cas_color(cas)
            f = fronts[(fronts["cas"] == cas) & (fronts["rate"] == rate)]
            ax.errorbar(f[X], f[Y], xerr=f[f"{X}_se"], yerr=f[f"{Y}_se"], color=color,
                        marker=".", lw=1.5, capsize=2, label=plotting.cas_label(cas))
            d = summary[(summary["cas"] == cas) & (summary["rate"] == rate)
                        & (summary["knob"] == setting_label(defaults.get(cas, {})))]
            ax.plot(d[X], d[Y], "o", mfc="none", mec=color, ms=10, mew=1.5)
            if tuned is not None:
                t = tuned[(tuned["cas"] == cas) & (tuned["rate"] == rate)]
                ax.plot(t[X], t[Y], "*", color=color, ms=14, mec="k", mew=0.6)
            p = ref[(ref["cas"] == cas) & (ref["rate"] == rate)]
            ax.plot(p[X], p[Y], "x", color=color, ms=9, mew=2)
            if tuned_table is not None:
                t = tuned_table[(tuned_table["cas"] == cas) & (tuned_table["rate"] == rate)]
                ax.errorbar(t[X], t[Y], xerr=t[f"{X}_se"], yerr=t[f"{Y}_se"], fmt="D",
                            color=color, ms=8, mec="k", mew=0.6, capsize=2)
        plotting.log_route_axis(ax, "x")
        plotting.log_nmac_axis(ax, "y")
        ax.set_title(f"rate {rate:g} flights / km²-h")
        ax.set_xlabel("Normalized route length")
    axes[0][0].set_ylabel("NMAC / flight hour (×10⁻³)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    shapes = [("o", "none", 9, "default setting"), ("*", "0.3", 12, "tuned (held-out seeds)"),
              ("x", "0.3", 9, "paper")]
    if tuned_table is not None and not tuned_table.empty:
        shapes.append(("D", "0.3", 7, "corrected, on the tuned table"))
    marks = [Line2D([], [], ls="none", marker=m, color="0.3", mfc=fc, ms=ms)
             for m, fc, ms, _ in shapes]
    # as many legend columns as the panels' width holds (a wider legend widens the figure)
    n_items = len(labels) + len(shapes)
    fig.legend(handles + marks, labels + [name for *_, name in shapes], loc="upper center",
               ncol=min(n_items, 9, max(3, 2 * len(rates) + 1)), bbox_to_anchor=(0.5, 0.0),
               fontsize=9)
    return fig
