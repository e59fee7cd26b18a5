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
# # Airspace simulations: Table "performance", the Pareto frontiers, encounter distributions
#
# Regenerates, from the airspace parquet files (`sim=airspace`, one per CAS x rate x seed):
#
# - **Table "performance"**: NMAC rate (`nmac_paper`, the paper's definition: NMAC pair-steps
#   per aircraft-second x 1e3, printed as "NMAC / flight hour x 1e-3"), normalized route length
#   (`route_len_norm`) and D_TV of the encounter distribution against No CAS at the same rate
#   and seed, as mean ± standard error over seeds, with the paper's values beside ours.
#   Also ours only: distinct NMAC events per flight hour (the aviation definition) and the
#   alert fraction. Written as `performance.csv` (tidy) and `performance.md`.
# - **Figure "pareto_takeoffrates"**: NMAC rate vs route length, one point per CAS and rate.
# - **Figure "distribution"**: the encounter distributions at take-off rates 5 and 40.

# %% tags=["parameters"]
import os

from dac.core.config import paths

# DAC_RESULTS / DAC_FIGURES, else the config's paths.multirun / paths.figures (under
# DAC_OUTPUTS or the project's outputs/, whatever folder the notebook is opened from)
RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
QUERY = os.environ.get("DAC_QUERY") or None  # pandas query on the result rows, or None
DIST_RATES = [5, 40]  # take-off rates of the encounter-distribution figure (the paper's)
SERIES_RATES = [40, 60]  # take-off rates of the figure "airborne_over_time"

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
import json

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Markdown, display
from matplotlib.lines import Line2D

from dac.analysis import plotting
from dac.analysis import summary as analysis
from dac.analysis.results import ResultsError
from dac.core import paper

plotting.setup_plots()
raw = analysis.load_kind(RESULTS, "airspace", QUERY)
if raw.empty:
    plotting.skip(f"no airspace results found under {analysis.resolve(RESULTS)}: table "
                "'performance', the Pareto figure and the encounter distributions are skipped "
                "(run: python -m dac.run -m sim=airspace cas=all rate=5,10,20,40,60)")
    summary = pd.DataFrame()
else:
    raw = analysis.add_d_tv(raw)
    summary = analysis.airspace_summary(raw)
    print(f"{len(raw)} runs from {raw['path'].nunique()} files: "
          f"CAS {sorted(raw['label'].unique())}, rates {sorted(raw['rate'].unique())}, "
          f"seeds per cell {summary['seeds'].min()}..{summary['seeds'].max()}")
    if "nocas" not in set(raw["cas"]):
        print("[note] no No CAS runs: D_TV (which compares against No CAS) is not available")
    missing = sorted(set(paper.CAS_ORDER) - set(raw["cas"]))
    if missing:
        print(f"[note] no runs yet for {[plotting.cas_label(c) for c in missing]}: their rows "
              "show the paper's values only")

# %% [markdown]
# ## Table "performance"

# %%
METRICS = {  # metric -> (title, display scale, decimals (the paper's), in the paper?)
    "nmac_paper": ("NMAC / flight hour (×10⁻³), the paper's definition", 1.0, 2, True),
    "route_len_norm": ("Normalized route length", 1.0, 3, True),
    "d_tv": ("D_TV vs No CAS (×10⁻²)", 100.0, 3, True),
    "nmac_events_per_fh": ("NMAC events / flight hour (aviation definition; ours only)", 1.0,
                           3, False),
    "alert_frac": ("Alert fraction (non-COC aircraft-steps; ours only)", 1.0, 3, False),
}

if not summary.empty:
    ours = []
    for m in METRICS:
        if m in summary:
            part = summary[["cas", "label", "rate", "seeds", m, f"{m}_se"]].rename(
                columns={m: "ours", f"{m}_se": "ours_se"})
            ours.append(part.assign(metric=m))
    ours = pd.concat(ours, ignore_index=True)
    ref = paper.performance().rename(columns={"value": "paper", "se": "paper_se"})
    table = ours.merge(ref, on=["metric", "cas", "rate"], how="outer")
    table["label"] = table["label"].fillna(table["cas"].map(plotting.cas_label))
    table = table[["metric", "cas", "label", "rate", "seeds", "ours", "ours_se", "paper",
                   "paper_se"]]
    table["_o"] = table["cas"].map(plotting.cas_sort_key)
    table["_m"] = table["metric"].map(list(METRICS).index)
    table = table.sort_values(["_m", "_o", "label", "rate"]).drop(columns=["_o", "_m"])

    lo, hi = int(summary["seeds"].min()), int(summary["seeds"].max())
    md = [f"Ours: mean ± s.e. over {lo if lo == hi else f'{lo}–{hi}'} seed(s) per cell "
          "(s.e. needs 2 or more); the paper's value in brackets; `-`: not run. "
          "Take-off rates in flights / km²-h."]
    # both simulator modes: one row per CAS, each cell "paper | ours | ours in the authors'
    # simulator mode" (sim.casim flags on, README "Why the paper's low-density numbers
    # differ")
    three_way = bool(table["label"].map(plotting.is_casim_label).any())
    if three_way:
        md[0] = md[0].replace("the paper's value in brackets", "each cell: **paper | ours | "
                              "ours with the authors' simulator behaviour (CASIM: shared "
                              "sensor, unwrapped heading error)**")
    for m, (title, scale, dec, in_paper) in METRICS.items():
        t = table[table["metric"] == m]
        if t["ours"].notna().sum() == 0 and not in_paper:
            continue
        rates = sorted(t["rate"].unique())
        rows = []
        pairs = plotting.ordered(t)
        if three_way:   # one row per CAS and variant, both modes in its cells
            pairs = list(dict.fromkeys((cas, plotting.default_label(lab)) for cas, lab in pairs))
        for cas, label in pairs:
            if m == "d_tv" and cas == "nocas":
                rows.append({"CAS": f"{label} (ref)", **{f"{rate:g}": "-" for rate in rates}})
                continue
            r = {"CAS": label}
            for rate in rates:
                c = t[(t["label"] == label) & (t["rate"] == rate)]
                if three_way:
                    k = t[(t["label"] == plotting.casim_label(label)) & (t["rate"] == rate)]
                    ref_row = c if len(c) else k
                    p = (plotting.fmt_pm(ref_row["paper"].iloc[0] * scale, decimals=dec)
                         if in_paper and len(ref_row) and np.isfinite(ref_row["paper"].iloc[0])
                         else "-")
                    parts = [p] + [plotting.fmt_pm(x["ours"].iloc[0] * scale,
                                                 x["ours_se"].iloc[0] * scale, dec)
                                   if len(x) and np.isfinite(x["ours"].iloc[0]) else "-"
                                   for x in (c, k)]
                    r[f"{rate:g}"] = " \\| ".join(parts)
                    continue
                if c.empty:
                    r[f"{rate:g}"] = ""
                    continue
                c = c.iloc[0]
                cell = plotting.fmt_pm(c["ours"] * scale, c["ours_se"] * scale, dec)
                if in_paper and np.isfinite(c["paper"]):
                    cell += f" ({plotting.fmt_pm(c['paper'] * scale, decimals=dec)})"
                r[f"{rate:g}"] = cell
            rows.append(r)
        md += ["", f"**{title}**", "", plotting.to_markdown(pd.DataFrame(rows))]
    caveat = paper.comparison_caveat(raw)
    mixed = analysis.code_states_note(raw)
    notes = [n for n in (caveat, mixed and f"Code state: {mixed}.") if n]
    markdown = "\n".join(([*notes, ""] if notes else []) + md)
    plotting.save_table(table, "performance", FIGURES, markdown)
    display(Markdown(markdown))

# %% [markdown]
# ## The corrected CAS: spread across trained networks, and the evaluation weight
#
# Each corrected CAS flies every trained network (`cas.train_seed`) on every traffic seed.
# Table "network_spread": per simulator mode, CAS and rate, the NMAC rate's mean ± s.e. over
# all networks x seeds, the s.e. of the network means and of the traffic-seed means, and
# which variance component dominates (a two-way random-effects ANOVA,
# `dac.analysis.summary.network_spread`). Table "wc_selection": the evaluation weight's sweep on
# held-out traffic seeds (the study's `wc_selection/` runs, kept out of every other table),
# mean ± s.e. over those seeds x networks, pooled over its rates; the chosen w_c is the lowest
# pooled mean of `study.wc_selection.metric` (`wc_selection.json`).

# %%
if not raw.empty and "train_seed" in raw and raw["train_seed"].notna().any():
    spread = pd.concat([analysis.network_spread(g, "nmac_paper").assign(mode=mode)
                        for mode, g in raw.groupby("mode", sort=True)], ignore_index=True)
    if not spread.empty:
        spread["CAS"] = spread["cas"].map(plotting.cas_label)
        cols = ["mode", "CAS", "rate", "networks", "seeds", "mean", "se", "se_networks",
                "se_traffic", "var_networks", "var_traffic", "var_residual", "dominant"]
        spread = spread[[c for c in cols if c in spread]]
        plotting.save_table(spread, "network_spread", FIGURES)
        display(Markdown(plotting.to_markdown(spread)))
held_out = (analysis.load_kind(RESULTS, "airspace", QUERY, verbose=False, selection=True)
            if not raw.empty else pd.DataFrame())
if not held_out.empty and "w_c" in held_out:
    choice_file = analysis.resolve(RESULTS) / "wc_selection.json"
    chosen = (json.loads(choice_file.read_text())["chosen_w_c"] if choice_file.exists()
              else {})
    rows = []
    for (cas, w_c), g in held_out.groupby(["cas", "w_c"], sort=True):
        row = {"CAS": plotting.cas_label(cas), "w_c": w_c,
               "rates": ", ".join(f"{r:g}" for r in sorted(g["rate"].unique())),
               "seeds x networks": len(g) // max(1, g["rate"].nunique())}
        for m in ("nmac_paper", "route_len_norm"):
            row[m] = plotting.fmt_pm(*analysis.mean_se(g[m].to_numpy(float)), decimals=3)
        row["chosen"] = "yes" if np.isclose(chosen.get(cas, np.nan), w_c) else ""
        rows.append(row)
    selection = pd.DataFrame(rows)
    plotting.save_table(selection, "wc_selection", FIGURES)
    display(Markdown(plotting.to_markdown(selection)))

# %% [markdown]
# The same numbers against the take-off rate (`plotting.performance_vs_rate`, the function
# `python -m dac.publish figures` draws the committed results with): one colour per CAS,
# ours circles and solid lines, the CASIM mode squares and dotted, with error bars (s.e.
# over each cell's runs); the paper's dashed with hollow circles; NMAC rate and route length
# on log scales.

# %%
if not summary.empty:
    try:
        fig, _ = plotting.performance_vs_rate(raw, paper.performance_wide())
        plotting.save_figure(fig, "performance_vs_rate", FIGURES)
    except ValueError as err:
        plotting.skip(f"figure performance_vs_rate: {err}")

# %% [markdown]
# ## Figure "pareto_takeoffrates": safety vs efficiency
#
# One row per simulator mode (ours; the authors' simulator behaviours, CASIM, where there are
# such runs), one panel per take-off rate; a point per CAS (ours filled with s.e. bars, the
# paper's hollow), the non-dominated points joined (ours solid, the paper's dashed). The
# paper's figure shows rates 20, 40 and 60; its table gives the points for every rate.

# %%
if not summary.empty:
    rates = sorted(summary["rate"].unique())
    colors = plotting.palette(summary)
    ref = paper.performance_wide()
    casim_of = summary["label"].map(plotting.is_casim_label)
    modes = [m for m in (False, True) if (casim_of == m).any()]
    nrow, ncol = len(modes), len(rates)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.4 * nrow), squeeze=False)
    for row, casim in enumerate(modes):
        for ax, rate in zip(axes[row], rates, strict=True):
            g = summary[(summary["rate"] == rate) & (casim_of == casim)]
            for _cas, label in plotting.ordered(g):
                r = g[g["label"] == label].iloc[0]
                ax.errorbar(r["route_len_norm"], r["nmac_paper"],
                            xerr=np.nan_to_num(r["route_len_norm_se"]),
                            yerr=np.nan_to_num(r["nmac_paper_se"]), color=colors[label],
                            marker="o", ms=7, capsize=3, ls="none", zorder=3)
            ok = g[["route_len_norm", "nmac_paper"]].notna().all(axis=1)
            front = g[ok][analysis.pareto_mask(g[ok]["route_len_norm"], g[ok]["nmac_paper"])]
            front = front.sort_values("route_len_norm")
            ax.plot(front["route_len_norm"], front["nmac_paper"], color="0.3", lw=1.5,
                    zorder=2)
            p = ref[(ref["rate"] == rate) & ref["cas"].isin(set(g["cas"]))]
            for r in p.itertuples():
                ax.plot(r.route_len_norm, r.nmac_paper, marker="o", ms=7, mfc="white",
                        mec=plotting.cas_color(r.cas), mew=1.6, ls="none", zorder=3)
            pf = p[analysis.pareto_mask(p["route_len_norm"], p["nmac_paper"])] if len(p) else p
            pf = pf.sort_values("route_len_norm")
            ax.plot(pf["route_len_norm"], pf["nmac_paper"], color="0.5", ls="--", lw=1.2)
            xs = pd.concat([g["route_len_norm"], p["route_len_norm"]]).dropna()
            lo, hi = 0.98, max(1.1, float(xs.max()) * 1.08) if len(xs) else 2.0
            plotting.log_route_axis(ax, "x", lo, hi)
            ax.set_ylim(bottom=0)
            mode = "CASIM simulator" if casim else "our simulator"
            ax.set_title(f"rate {rate:g} flights / km²-h, {mode}", fontsize=9)
            ax.set_xlabel("Normalized route length")
        axes[row][0].set_ylabel("NMAC / flight hour (×10⁻³)")
    # one entry per CAS (its colour in every row), then the three marker styles
    seen = {}
    for cas, label in plotting.ordered(summary):
        seen.setdefault(cas, colors[label])
    handles = [Line2D([], [], color=c, marker="o", ls="none", ms=7,
                      label=plotting.cas_label(cas)) for cas, c in seen.items()]
    handles += [Line2D([], [], color="0.3", marker="o", ms=7, lw=1.5, label="ours, frontier"),
                Line2D([], [], color="0.5", marker="o", ms=7, mfc="white", ls="--", lw=1.2,
                       label="paper, frontier")]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 5), fontsize=9,
               frameon=False)
    fig.suptitle("Pareto frontiers between safety and efficiency"
                 + ("  (short runs: not like for like with the paper)"
                    if paper.comparison_caveat(raw) else ""))
    fig.tight_layout(rect=(0, 0.07 + 0.04 * (len(handles) > 5), 1, 1))
    plotting.save_figure(fig, "pareto", FIGURES)

# %% [markdown]
# ## Figure "distribution": encounter distributions
#
# For every aircraft-step with at least one intruder within the sensing range, the number of
# intruders (1..5, ≥6), as a fraction of such steps (mean over seeds). Ours left, the
# paper's right (hatched) for each CAS.

# %%
if not summary.empty and not set(analysis.ENCOUNTER_BINS) <= set(summary.columns):
    plotting.skip("airspace results carry no enc_* columns: encounter distributions skipped")
elif not summary.empty:
    have = sorted(summary["rate"].unique())
    rates = [r for r in DIST_RATES if r in have]
    if not rates:
        rates = sorted({have[0], have[-1]})
        print(f"[note] no results at rates {DIST_RATES}; showing rates {rates} instead")
    ref = paper.encounter_distribution_wide()
    bins = list(analysis.ENCOUNTER_BINS)
    bin_colors = plt.get_cmap("coolwarm")(np.linspace(0.0, 0.85, len(bins)))
    fig, axes = plt.subplots(len(rates), 1, figsize=(12, 3.9 * len(rates)), squeeze=False)
    for ax, rate in zip(axes[:, 0], rates, strict=True):
        g = summary[summary["rate"] == rate]
        groups = plotting.ordered(g)
        ticks, ticklabels = [], []
        for i, (cas, label) in enumerate(groups):
            ours = g[g["label"] == label][bins].to_numpy(float)[0]
            ours = ours / ours.sum() if ours.sum() > 0 else ours
            bars = [(i - 0.2, ours, "ours", None)]
            pr = ref[(ref["rate"] == rate) & (ref["cas"] == cas)]
            if len(pr):
                bars.append((i + 0.2, pr[bins].to_numpy(float)[0], "paper", "///"))
            for x, dist, _, hatch in bars:
                bottom = 0.0
                for b, (f, c) in enumerate(zip(dist, bin_colors, strict=True)):
                    ax.bar(x, f, 0.38, bottom=bottom, color=c, edgecolor="black", lw=0.6,
                           hatch=hatch, alpha=0.75 if hatch else 1.0,
                           label=plotting.ENCOUNTER_LABELS[b] if (i == 0 and x < i) else None)
                    bottom += f
            dtv = g[g["label"] == label]["d_tv"].iloc[0] if "d_tv" in g else np.nan
            ours_tick = "ours" + (f"\nD_TV {dtv:.3f}" if cas != "nocas" and np.isfinite(dtv)
                                  else "")
            ticks += [i - 0.2] + ([i + 0.2] if len(pr) else [])
            ticklabels += [ours_tick] + (["paper"] if len(pr) else [])
            ax.text(i, -0.2, label, ha="center", va="top", fontsize=10, weight="bold",
                    transform=ax.get_xaxis_transform())
        ax.set_xticks(ticks, ticklabels, fontsize=8.5)
        ax.set_ylim(0, 1)
        ax.set_ylabel("Distribution")
        ax.set_title(f"Take-off rate = {rate:g} flights / km²-h")
        ax.legend(title="intruders", loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Encounter distribution (D_TV: vs No CAS, ours)")
    fig.tight_layout()
    plotting.save_figure(fig, "encounter_distribution", FIGURES)
    cols = ["cas", "label", "rate", "seeds", *bins, "d_tv"]
    plotting.save_table(summary[[c for c in cols if c in summary]], "encounter_distribution",
                      FIGURES)

# %% [markdown]
# ## Figure "airborne_over_time": the gridlock as it builds
#
# From the per-run time series (`sim.timeseries.every_s` > 0, on in the study's airspace
# sweeps; `<sim>_timeseries.parquet` beside each row): aircraft airborne, NMAC pair-steps so
# far and locked pairs (docs/use/visualisation.md) against time, per CAS (mean over seeds and
# networks), one row per take-off rate of SERIES_RATES; our simulator mode only.

# %%
try:
    series = analysis.load_timeseries(RESULTS, QUERY)
except ResultsError:
    series = pd.DataFrame()
if not series.empty:
    series = series[series["mode"] != analysis.CASIM_MODE]
    series = series[series["rate"].isin(SERIES_RATES)]
if series.empty:
    plotting.skip("no time series at rates " + ", ".join(map(str, SERIES_RATES)) + " under "
                  f"{analysis.resolve(RESULTS)}: figure 'airborne_over_time' skipped (run: "
                  "python -m dac.run -m sim=airspace cas=all rate=40,60 "
                  "sim.timeseries.every_s=10)")
else:
    rates = sorted(series["rate"].unique())
    colors = plotting.palette(series)
    cols = (("airborne", "aircraft airborne"), ("nmac_pair_steps", "NMAC pair-steps so far"),
            ("locked_pairs", "locked pairs now"))
    fig, axes = plt.subplots(len(rates), len(cols), figsize=(4.4 * len(cols), 3.3 * len(rates)),
                             squeeze=False)
    for row, rate in enumerate(rates):
        g = series[series["rate"] == rate]
        for ax, (col, title) in zip(axes[row], cols, strict=True):
            for _cas, label in plotting.ordered(g):
                m = g[g["label"] == label].groupby("time_s")[col].mean()
                ax.plot(m.index, m.to_numpy(), color=colors[label], lw=1.6, label=label)
            ax.set_title(f"{title}, rate {rate:g}", fontsize=10)
            ax.set_xlabel("time (s)")
            if col == "nmac_pair_steps":
                ax.set_yscale("symlog", linthresh=10)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 7), frameon=False)
    fig.suptitle("Airborne aircraft, NMAC pair-steps and locked pairs over time")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    plotting.save_figure(fig, "airborne_over_time", FIGURES)
