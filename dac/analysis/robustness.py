"""Does the ranking survive real surveillance? The rows of `experiment=surveillance` read per
(rate, surveillance level, unequipped share): each CAS's NMAC rate with its 95 % interval
(networks as a random effect), its paired difference to a reference CAS on the same traffic
seeds, Holm's adjustment over every comparison of the table, and whether the ranking of the
CAS by mean NMAC is the one under ideal surveillance with every flight equipped.

    rows = analysis.load_kind(ROOT, "airspace")           # dac.analysis.summary
    table = robustness.table(robustness.tidy(rows))
    robustness.plot(table, figures)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from dac.analysis import pareto, plotting, stats
from dac.analysis.budget import best_on_tune, grid_interval, runs_grid

IDEAL = ("ideal", 0.0)        # the reference condition: perfect surveillance, all equipped
CONDITION = ["rate", "level", "unequipped"]
ROUTE = "route_len_norm"


def _level(overrides: str) -> str:
    for tok in str(overrides or "").split():
        key, _, value = tok.partition("=")
        if key.lstrip("+~") in ("sim/surveillance", "sim.surveillance"):
            return value
    return "ideal"


def _share(overrides: str) -> float:
    for tok in str(overrides or "").split():
        key, _, value = tok.partition("=")
        if key.lstrip("+~") == "sim.equipage.fraction":
            return float(value)
    return 0.0


def tidy(rows: pd.DataFrame) -> pd.DataFrame:
    """Airspace rows with `level` (the surveillance preset) and `unequipped` (the share of
    flights without a CAS) read from each row's overrides."""
    out = rows.copy()
    out["level"] = out["overrides"].map(_level)
    out["unequipped"] = out["overrides"].map(_share)
    if "train_seed" not in out:
        out["train_seed"] = np.nan
    return out


def table(rows: pd.DataFrame, reference: str = "vicas_multi", value: str = "nmac_paper",
          alpha: float = 0.05, by=()) -> pd.DataFrame:
    """One row per (`by`..., rate, level, unequipped, cas): mean and 95 % interval of `value`
    (and of the route length where the rows have it), the paired difference to the
    condition's reference CAS (`reference`, or the rows' own `reference` column where they
    have one: the verdict's best at a budget; CI, p, Holm-adjusted call over the whole
    table), the CAS's rank by mean within its condition, whether the condition's ranking is
    the one under ideal surveillance with every flight equipped (same `by` and rate), and
    `reference_holds`: no CAS significantly below the reference in the condition."""
    cond_cols = [*by, *CONDITION]
    out = []
    for cond, g in rows.groupby(cond_cols, sort=True):
        ref_cas = g["reference"].iloc[0] if "reference" in g else reference
        ref = g[g["cas"] == ref_cas]
        ref_grid = runs_grid(ref, value) if len(ref) else None
        for cas, c in g.groupby("cas", sort=False):
            grid = runs_grid(c, value)
            mean, lo, hi = grid_interval(grid)
            row = dict(zip(cond_cols, cond, strict=True), cas=cas, reference=ref_cas,
                       mean=mean, lo=lo, hi=hi, networks=grid.shape[0], seeds=grid.shape[1])
            if ROUTE in c:
                row["route"], row["route_lo"], row["route_hi"] = grid_interval(runs_grid(c, ROUTE))
            if "knob" in c:
                row["knob"] = c["knob"].iloc[0]
            if cas != ref_cas and ref_grid is not None:
                seeds = sorted(set(grid.columns) & set(ref_grid.columns))
                if len(seeds) > 1:
                    cmp = stats.paired_difference(grid[seeds].to_numpy(),
                                                  ref_grid[seeds].to_numpy())
                    row.update(diff=cmp.diff, diff_lo=cmp.lo, diff_hi=cmp.hi, p=cmp.p)
            out.append(row)
    df = pd.DataFrame(out)
    if df.empty:
        return df
    for col in ("diff", "diff_lo", "diff_hi", "p", "p_holm"):
        if col not in df:
            df[col] = np.nan
    tested = df["p"].notna()
    df["significant"] = False
    if tested.any():
        reject, adjusted = stats.holm(df.loc[tested, "p"].to_numpy(), alpha)
        df.loc[tested, "p_holm"] = adjusted
        df.loc[tested, "significant"] = reject
    df["rank"] = df.groupby(cond_cols)["mean"].rank(method="min").astype(int)
    order = {cond: tuple(g.sort_values(["mean", "cas"])["cas"])
             for cond, g in df.groupby(cond_cols)}
    n = len(by) + 1         # the `by` columns and the rate: what the ideal condition shares

    def key(r):
        return tuple(r[c] for c in cond_cols)

    df["ranking_as_ideal"] = [order[key(r)] == order.get((*key(r)[:n], *IDEAL))
                              for _, r in df.iterrows()]
    below = df["significant"] & (df["diff"] < 0)
    beaten = {cond for cond, b in zip(map(tuple, df[cond_cols].to_numpy()), below,
                                      strict=True) if b}
    df["reference_holds"] = [tuple(r) not in beaten for r in df[cond_cols].to_numpy()]
    return df.sort_values([*cond_cols, "rank", "cas"], ignore_index=True)


def budget_label(direction: str, value: float) -> str:
    """A verdict budget as the pages name it: `route ≤ 1.3`, `NMAC ≤ 6`."""
    return f"{'route' if direction == 'route' else 'NMAC'} ≤ {value:g}"


def budget_rows(rows: pd.DataFrame, choices: pd.DataFrame) -> pd.DataFrame:
    """`rows` (tidy, with the `knob` label of `pareto.knob_rows`) once per verdict budget
    whose choice they fly: each (rate, cas, knob) row under every budget of `choices`
    (`budget.choose`'s rows with `best`, the best CAS on the held-out seeds) that chose that
    setting, with `budget` (its label) and `reference` (that budget's best CAS). A CAS
    without knobs (No CAS: knob '') joins every budget of its rate."""
    chosen = choices[choices["status"] == "chosen"]
    frames = []
    for (direction, rate, value), group in chosen.groupby(["direction", "rate", "budget"],
                                                         sort=True):
        at = rows[rows["rate"] == rate]
        pick = at["knob"].eq("")
        for cas, knob in zip(group["cas"], group["knob"], strict=True):
            pick |= (at["cas"] == cas) & (at["knob"] == knob)
        frames.append(at[pick].assign(budget=budget_label(direction, value),
                                      reference=group["best"].iloc[0]))
    return pd.concat(frames, ignore_index=True) if frames else rows.iloc[0:0].assign(
        budget="", reference="")


def plot(df: pd.DataFrame, figures, name: str = "surveillance") -> None:
    """`draw` saved as `<figures>/<name>.png` and `.pdf`."""
    import matplotlib.pyplot as plt

    fig = draw(df)
    plotting.save_figure(fig, name, figures)
    plt.close(fig)


def draw(df: pd.DataFrame):
    """NMAC against the surveillance level per CAS, one panel per rate (and one row of
    panels per verdict budget where the table has them), one line style per unequipped
    share, log NMAC axis, 95 % intervals as bars. Returns the figure."""
    import matplotlib.pyplot as plt

    rates = sorted(df["rate"].unique())
    budgets = list(dict.fromkeys(df["budget"])) if "budget" in df else [None]
    levels = list(dict.fromkeys(["ideal", "adsb", "degraded", *sorted(df["level"].unique())]))
    levels = [lv for lv in levels if lv in set(df["level"])]
    styles = ["-", "--", ":", "-."]
    fig, axes = plt.subplots(len(budgets), len(rates), figsize=(4.5 * len(rates),
                                                                3.6 * len(budgets) + 0.4),
                             squeeze=False)
    for row, bud in zip(axes, budgets, strict=True):
        for ax, rate in zip(row, rates, strict=True):
            d = df[(df["rate"] == rate) & ((df["budget"] == bud) if bud is not None else True)]
            for k, share in enumerate(sorted(d["unequipped"].unique())):
                for cas, c in d[d["unequipped"] == share].groupby("cas"):
                    c = c.set_index("level").reindex(levels)
                    x = np.arange(len(levels)) + 0.04 * k
                    err = np.vstack([c["mean"] - c["lo"], c["hi"] - c["mean"]])
                    ax.errorbar(x, c["mean"], yerr=np.where(np.isfinite(err), err, 0),
                                ls=styles[k % len(styles)], marker="o", ms=4,
                                color=plotting.cas_color(cas), capsize=2,
                                label=f"{plotting.cas_label(cas)}, {share:.0%} unequipped")
            ax.set_xticks(range(len(levels)), levels)
            plotting.log_nmac_axis(ax)
            where = f"rate {rate:g} flights / km²-h"
            ax.set_title(where if bud is None else f"{bud}, {where}", fontsize=9)
            ax.set_xlabel("surveillance level")
        row[0].set_ylabel("NMAC / flight hour (×10⁻³)")
    handles, labels = axes[0][-1].get_legend_handles_labels()
    for ax in axes.flat:
        h, lab = ax.get_legend_handles_labels()
        for one, text in zip(h, lab, strict=True):
            if text not in labels:
                handles.append(one)
                labels.append(text)
    axes[0][-1].legend(handles, labels, fontsize=7, loc="upper left",
                       bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return fig


def with_best(choices: pd.DataFrame) -> pd.DataFrame:
    """`budget.choose`'s rows with `best`: per (direction, rate, budget) the best CAS on the
    held-out seeds (`budget.best_on_tune`), the reference the others are compared with."""
    out = choices.copy()
    out["best"] = None
    for (direction, _, _), g in out.groupby(["direction", "rate", "budget"], sort=False):
        out.loc[g.index, "best"] = best_on_tune(g, direction)
    return out


def verdict_table(raw: pd.DataFrame, grids: dict, choices: pd.DataFrame,
                  alpha: float = 0.05) -> pd.DataFrame:
    """The robustness table of a verdict-driven run (`python -m dac.robustness`): the
    airspace rows `raw` (knobs read with `grids`, the verdict's; No CAS has none) under every
    budget of `choices` (`with_best`'s rows) that chose their setting, each condition's CAS
    compared with that budget's best on the held-out seeds (`table`, by budget)."""
    rows = tidy(pareto.knob_rows(raw, {**grids, "nocas": {}}))
    return table(budget_rows(rows, choices), by=("budget",), alpha=alpha)


def markdown(df: pd.DataFrame, value: str = "NMAC (×10⁻³)", decimals: int = 2) -> str:
    """The table as the pages print it: per condition each CAS's NMAC with its interval, its
    paired difference to the condition's reference (`*`: significant after Holm), rank,
    whether the ranking is ideal's and whether the reference holds."""
    def ci(m, lo, hi):
        return plotting.fmt_pm(m, decimals=decimals) + (
            "" if pd.isna(lo) else f" [{lo:.{decimals}f}, {hi:.{decimals}f}]")

    view = df.assign(
        CAS=df["cas"].map(plotting.cas_label),
        reference=df["reference"].map(plotting.cas_label),
        value=[ci(m, lo, hi) for m, lo, hi in zip(df["mean"], df["lo"], df["hi"],
                                                  strict=True)],
        difference=[("" if pd.isna(d) else
                     f"{d:+.{decimals}f} [{a:+.{decimals}f}, {b:+.{decimals}f}]"
                     + (" *" if s else ""))
                    for d, a, b, s in zip(df["diff"], df["diff_lo"], df["diff_hi"],
                                          df["significant"], strict=True)],
        unequipped=[f"{u:.0%}" for u in df["unequipped"]])
    cols = [c for c in ("budget", "rate", "level", "unequipped", "CAS", "knob", "value",
                        "reference", "difference", "rank", "ranking_as_ideal",
                        "reference_holds") if c in view]
    return plotting.to_markdown(view[cols].rename(columns={
        "value": value, "knob": "setting", "difference": "difference to the reference"}))


def stress_table(raw: pd.DataFrame, grids: dict, choices: pd.DataFrame, rate,
                 alpha: float = 0.05) -> pd.DataFrame:
    """The robustness table of the stress test (`sim=stress`, every flight equipped) flown at
    the verdict's choices at `rate`: per run (seed x network) the P(NMAC) averaged over the
    numbers of aircraft flown (each N weighted alike), read per budget and level as
    `verdict_table` reads the airspace (`table`, value `p_nmac`)."""
    rows = tidy(pareto.knob_rows(raw, {**grids, "nocas": {}}))
    keys = ["cas", "knob", "level", "unequipped", "seed", "train_seed"]
    rows = rows.groupby(keys, dropna=False)["p_nmac"].mean().reset_index()
    rows["rate"] = float(rate)
    at = choices[choices["rate"] == float(rate)]
    return table(budget_rows(rows, at), value="p_nmac", by=("budget",), alpha=alpha)
