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

import math

import numpy as np
import pandas as pd

from dac.analysis import plotting, stats
from dac.analysis.budget import runs_grid

IDEAL = ("ideal", 0.0)        # the reference condition: perfect surveillance, all equipped
CONDITION = ["rate", "level", "unequipped"]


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
          alpha: float = 0.05) -> pd.DataFrame:
    """One row per (rate, level, unequipped, cas): mean and 95 % interval of `value`, the
    paired difference to `reference` (CI, p, Holm-adjusted call over the whole table), the
    CAS's rank by mean within its condition and whether the condition's ranking is the one
    under ideal surveillance with every flight equipped at the same rate."""
    out = []
    for cond, g in rows.groupby(CONDITION, sort=True):
        ref = g[g["cas"] == reference]
        ref_grid = runs_grid(ref, value) if len(ref) else None
        for cas, c in g.groupby("cas", sort=False):
            grid = runs_grid(c, value)
            mean, lo, hi = (stats.mean_interval(grid.to_numpy()) if grid.shape[1] > 1
                            else (float(grid.to_numpy().mean()), math.nan, math.nan))
            row = dict(zip(CONDITION, cond, strict=True), cas=cas, mean=mean, lo=lo, hi=hi,
                       networks=grid.shape[0], seeds=grid.shape[1])
            if cas != reference and ref_grid is not None:
                seeds = sorted(set(grid.columns) & set(ref_grid.columns))
                if len(seeds) > 1:
                    cmp = stats.paired_difference(grid[seeds].to_numpy(),
                                                  ref_grid[seeds].to_numpy())
                    row.update(diff=cmp.diff, diff_lo=cmp.lo, diff_hi=cmp.hi, p=cmp.p)
            out.append(row)
    df = pd.DataFrame(out)
    if df.empty:
        return df
    for col in ("diff", "diff_lo", "diff_hi", "p"):
        if col not in df:
            df[col] = np.nan
    tested = df["p"].notna()
    df["significant"] = False
    if tested.any():
        reject, adjusted = stats.holm(df.loc[tested, "p"].to_numpy(), alpha)
        df.loc[tested, "p_holm"] = adjusted
        df.loc[tested, "significant"] = reject
    df["rank"] = df.groupby(CONDITION)["mean"].rank(method="min").astype(int)
    order = {cond: tuple(g.sort_values(["mean", "cas"])["cas"])
             for cond, g in df.groupby(CONDITION)}
    df["ranking_as_ideal"] = [order[(r.rate, r.level, r.unequipped)] ==
                              order.get((r.rate, *IDEAL)) for r in df.itertuples()]
    return df.sort_values([*CONDITION, "rank", "cas"], ignore_index=True)


def plot(df: pd.DataFrame, figures, name: str = "surveillance") -> None:
    """NMAC against the surveillance level per CAS, one panel per rate (one line style per
    unequipped share), log NMAC axis, 95 % intervals as bars."""
    import matplotlib.pyplot as plt

    rates = sorted(df["rate"].unique())
    levels = list(dict.fromkeys(["ideal", "adsb", "degraded", *sorted(df["level"].unique())]))
    levels = [lv for lv in levels if lv in set(df["level"])]
    styles = ["-", "--", ":", "-."]
    fig, axes = plt.subplots(1, len(rates), figsize=(4.5 * len(rates), 4), squeeze=False)
    for ax, rate in zip(axes[0], rates, strict=True):
        d = df[df["rate"] == rate]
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
        ax.set_title(f"rate {rate:g} flights / km²-h")
        ax.set_xlabel("surveillance level")
    axes[0][0].set_ylabel("NMAC / flight hour (×10⁻³)")
    axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    plotting.save_figure(fig, name, figures)
    plt.close(fig)
