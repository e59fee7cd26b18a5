# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Stress tests: NMAC probability, closing speed, NMAC severity
#
# From the stress-test parquet files (`sim=stress`; N = 2..7 aircraft on an annulus, each
# heading for the far side): figure "resolve_nmac" (probability of an NMAC per episode vs N),
# figure "veff" (v_closing / v_cruise vs N) and table "severe" (mean NMAC severity
# max(0, 1 - d_min / 150 m) over the NMACs of every N). Ours solid, the paper's dashed.

# %% tags=["parameters"]
import os

from dac.core.config import paths

# DAC_RESULTS / DAC_FIGURES, else the config's paths.multirun / paths.figures (under
# DAC_OUTPUTS or the project's outputs/, whatever folder the notebook is opened from)
RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
QUERY = os.environ.get("DAC_QUERY") or None  # pandas query on the result rows, or None

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Markdown, display
from matplotlib.lines import Line2D

from dac.analysis import plotting
from dac.analysis import summary as analysis
from dac.core import paper

plotting.setup_plots()
raw = analysis.load_kind(RESULTS, "stress", QUERY)
if raw.empty:
    plotting.skip(f"no stress-test results found under {analysis.resolve(RESULTS)}: figures "
                "'resolve_nmac', 'veff' and table 'severe' skipped "
                "(run: python -m dac.run -m sim=stress cas=all)")
    stress = pd.DataFrame()
else:
    if "episodes" not in raw:
        raw["episodes"] = 1
    raw["nmacs"] = raw["p_nmac"] * raw["episodes"]
    rows = []
    for (cas, label, n), g in raw.groupby(["cas", "label", "n_aircraft"]):
        p, p_se = analysis.pooled_proportion(g, "p_nmac", "episodes")
        if len(g) == 1 and "p_nmac_se" in g:
            p_se = float(g["p_nmac_se"].iloc[0])
        w = g["episodes"].to_numpy(float)
        v = float(np.average(g["v_closing_ratio"], weights=w))
        _, v_se = analysis.mean_se(g["v_closing_ratio"])  # over seeds (NaN for one seed)
        row = {"cas": cas, "label": label, "n_aircraft": int(n), "seeds": g["seed"].nunique(),
               "episodes": int(w.sum()), "p_nmac": p, "p_nmac_se": p_se,
               "v_closing_ratio": v, "v_closing_ratio_se": v_se,
               "nmacs": float(g["nmacs"].sum())}
        for col in ("resolution_time_s", "all_arrived_frac", "alert_frac"):
            if col in g:
                row[col] = float(np.nanmean(g[col])) if g[col].notna().any() else np.nan
        sev = g[["severity_mean", "nmacs"]].dropna()
        sev = sev[sev["nmacs"] > 0]
        row["severity_mean"] = (float(np.average(sev["severity_mean"], weights=sev["nmacs"]))
                                if len(sev) else np.nan)
        rows.append(row)
    stress = pd.DataFrame(rows)
    print(f"{len(raw)} rows: CAS {sorted(stress['label'].unique())}, "
          f"N = {sorted(stress['n_aircraft'].unique())}, "
          f"episodes per cell {stress['episodes'].min()}..{stress['episodes'].max()}")
    plotting.save_table(stress, "stress", FIGURES)


# %%
def stress_figure(column: str, ylabel: str, title: str, name: str, log: bool = False) -> None:
    """Ours (solid, ± s.e.) and the paper's (dashed) against N; `log`: a log y axis (the
    NMAC probabilities span three decades; a zero is drawn on the axis floor)."""
    colors = plotting.palette(stress)
    ref = paper.stress()
    fig, ax = plt.subplots(figsize=(7, 4.6))
    for _cas, label in plotting.ordered(stress):
        g = stress[stress["label"] == label].sort_values("n_aircraft")
        ax.errorbar(g["n_aircraft"], g[column], yerr=g[f"{column}_se"].fillna(0),
                    color=colors[label], marker="o", lw=2, capsize=3, label=label)
    for cas in paper.CAS_ORDER:
        p = ref[ref["cas"] == cas]
        if cas in set(stress["cas"]) and len(p):
            ax.errorbar(p["n_aircraft"], p[column], yerr=p[f"{column}_se"],
                        color=plotting.CAS_COLORS[cas], ls="--", marker="o", mfc="white", lw=1.2,
                        capsize=2, alpha=0.9)
    ax.set_xlabel("Number of aircraft")
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log", nonpositive="clip")
        zeros = stress[stress[column] <= 0]
        if len(zeros):
            print(f"[note] {len(zeros)} cell(s) with {column} = 0 are drawn on the axis floor")
    if paper.comparison_caveat(raw):
        title += "\n(fewer episodes than the paper's: not like for like)"
    ax.set_xticks(sorted(set(stress["n_aircraft"]) | set(paper.N_AIRCRAFT)))
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="grey", marker="o", lw=2),
                Line2D([], [], color="grey", marker="o", mfc="white", ls="--", lw=1.2)]
    labels += ["ours (± s.e.)", "paper (± s.e.)"]
    ax.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax.set_title(title)
    plotting.save_figure(fig, name, FIGURES)


if not stress.empty:
    stress_figure("p_nmac", "Probability of NMAC (per episode)",
                  "Probability of NMAC vs number of aircraft", "stress_nmac", log=True)
    caveat = paper.comparison_caveat(raw)
    if caveat:
        display(Markdown(caveat))
    stress_figure("v_closing_ratio", "v_closing / v_cruise",
                  "Speed efficiency vs number of aircraft", "stress_closing_speed")
    if stress["v_closing_ratio_se"].isna().all():
        print("[note] one seed per cell: our closing-speed ratio has no error bar")

# %% [markdown]
# ## Table "severe": NMAC severity
#
# Ours: the mean over every NMAC of every N (cells weighted by their NMAC count), with the
# standard error across the (N, seed) cells (the result files keep one mean per cell); the
# paper's beside it.

# %%
if not stress.empty:
    ref = paper.severity().set_index("cas")
    rows = []
    cells = raw[(raw["nmacs"] > 0) & raw["severity_mean"].notna()]
    labels = plotting.ordered(stress)
    for cas, label in labels:
        g = cells[cells["label"] == label]
        n = float(g["nmacs"].sum())
        m = float(np.average(g["severity_mean"], weights=g["nmacs"])) if n > 0 else np.nan
        _, se = analysis.mean_se(g["severity_mean"])
        rows.append({"cas": cas, "label": label, "nmacs": int(round(n)), "cells": len(g),
                     "severity": m, "severity_se": se,
                     "paper": ref["severity"].get(cas, np.nan),
                     "paper_se": ref["severity_se"].get(cas, np.nan)})
    sev = pd.DataFrame(rows)
    md = plotting.to_markdown(pd.DataFrame({
        "CAS": sev["label"],
        "NMAC severity (ours)": [plotting.fmt_pm(v, s, 4) for v, s in
                                 zip(sev["severity"], sev["severity_se"], strict=True)],
        "NMACs": sev["nmacs"],
        "paper": [plotting.fmt_pm(v, s, 4) for v, s in
                  zip(sev["paper"], sev["paper_se"], strict=True)]}))
    caveat = paper.comparison_caveat(raw)
    md = (caveat + "\n\n" + md) if caveat else md
    plotting.save_table(sev, "severity", FIGURES, md)
    display(Markdown(md))
    if sev["severity"].notna().any():
        colors = plotting.palette(stress)
        fig, ax = plt.subplots(figsize=(7, 4.2))
        x = np.arange(len(sev))
        ax.bar(x - 0.2, sev["severity"], 0.38, yerr=sev["severity_se"].fillna(0), capsize=3,
               color=[colors[lb] for lb in sev["label"]], edgecolor="black", label="ours")
        ax.bar(x + 0.2, sev["paper"], 0.38, yerr=sev["paper_se"].fillna(0), capsize=3,
               color=[colors[lb] for lb in sev["label"]], edgecolor="black", alpha=0.45,
               hatch="///", label="paper")
        ax.set_xticks(x, sev["label"], rotation=20, ha="right")
        ax.set_ylabel("NMAC severity, max(0, 1 - d_min / 150 m)")
        ax.set_title("NMAC severity in the stress tests (mean ± s.e.)")
        ax.legend()
        plotting.save_figure(fig, "severity", FIGURES)
    else:
        plotting.skip("no NMACs in the stress-test results: nothing to show in the severity plot")
