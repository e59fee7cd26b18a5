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
# # Alert frequency vs number of intruders (figure "sensitivity")
#
# From the alerts parquet files (`sim=alerts`): for k = 1..8 intruders inside the sensing
# range, the fraction of random encounters in which the ownship's CAS issues a non-COC
# advisory. Ours (pooled over seeds, binomial s.e.) solid, the paper's dashed.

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
import pandas as pd
from IPython.display import Markdown, display
from matplotlib.lines import Line2D

from dac.analysis import plotting
from dac.analysis import summary as analysis
from dac.core import paper

plotting.setup_plots()
raw = analysis.load_kind(RESULTS, "alerts", QUERY)
if raw.empty:
    plotting.skip(f"no alert-frequency results found under {analysis.resolve(RESULTS)}: figure "
                "'sensitivity' skipped (run: python -m dac.run -m sim=alerts cas=all)")
    alerts = pd.DataFrame()
else:
    rows = []
    for (cas, label, k), g in raw.groupby(["cas", "label", "n_intruders"]):
        n = g["samples"] if "samples" in g else pd.Series(1, index=g.index)
        f, se = analysis.pooled_proportion(g.assign(_n=n), "alert_freq", "_n")
        rows.append({"cas": cas, "label": label, "n_intruders": int(k), "alert_freq": f,
                     "alert_freq_se": se, "samples": int(n.sum()),
                     "seeds": g["seed"].nunique() if "seed" in g else 1})
    alerts = pd.DataFrame(rows)
    print(f"{len(raw)} rows: CAS {sorted(alerts['label'].unique())}, "
          f"k = {sorted(alerts['n_intruders'].unique())}")

# %%
if not alerts.empty:
    colors = plotting.palette(alerts)
    ref = paper.alerts()
    fig, ax = plt.subplots(figsize=(7, 4.6))
    for _cas, label in plotting.ordered(alerts):
        g = alerts[alerts["label"] == label].sort_values("n_intruders")
        ax.errorbar(g["n_intruders"], g["alert_freq"], yerr=g["alert_freq_se"],
                    color=colors[label], marker="o", lw=2, capsize=3, label=label)
    for cas in paper.CAS_ORDER:
        p = ref[ref["cas"] == cas]
        if cas in set(alerts["cas"]) and len(p):
            ax.plot(p["n_intruders"], p["alert_freq"], color=plotting.CAS_COLORS[cas], ls="--",
                    marker="o", mfc="white", lw=1.2)
    ax.set_xlabel("Number of intruders")
    ax.set_ylabel("Alert frequency (P[non-COC advisory])")
    ax.set_xticks(sorted(set(alerts["n_intruders"]) | set(paper.N_INTRUDERS)))
    ax.set_ylim(bottom=0)
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="grey", marker="o", lw=2),
                Line2D([], [], color="grey", marker="o", mfc="white", ls="--", lw=1.2)]
    labels += ["ours (± s.e.)", "paper"]
    ax.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax.set_title("Probability of a non-COC advisory vs number of intruders")
    caveat = paper.comparison_caveat(raw)
    if caveat:
        display(Markdown(caveat))
        ax.set_title("Probability of a non-COC advisory vs number of intruders\n"
                     "(fewer samples than the paper's: not like for like)", fontsize=10)
    plotting.save_figure(fig, "alert_frequency", FIGURES)
    plotting.save_table(alerts, "alert_frequency", FIGURES)
