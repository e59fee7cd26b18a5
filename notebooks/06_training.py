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
# # Training curves of the deep correction
#
# From the correction's training logs (`<artifacts>/correction/<hash>.log.csv`, one row every
# `log_every` environment steps, written by `python -m dac.train`): episode return, TD loss,
# NMACs per episode, arrival rate, alert fraction and epsilon against environment steps.
# One line per trained network (its encoding and length from the artifact's key file), a
# rolling mean over the raw points (faint).

# %% tags=["parameters"]
import os

from dac.core.config import paths

# DAC_RESULTS / DAC_FIGURES, else the config's paths.multirun / paths.figures (under
# DAC_OUTPUTS or the project's outputs/, whatever folder the notebook is opened from)
RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
TRAINING_LOGS = os.environ.get("DAC_TRAINING_LOGS") or None  # None: search the defaults
QUERY = os.environ.get("DAC_QUERY") or None  # (not used here)

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import EngFormatter

from dac.analysis import plotting
from dac.analysis import summary as analysis

plotting.setup_plots()
if TRAINING_LOGS:
    search = [TRAINING_LOGS]
else:  # the first of: the results folder, the artifacts beside it, the default artifacts
    res = analysis.resolve(RESULTS)
    search = [res, res.parent.parent / "artifacts" / "correction",
              paths()["artifacts"] / "correction"]
for folder in search:
    logs = analysis.training_logs(folder)
    if not logs.empty:
        break
if logs.empty:
    plotting.skip("no correction training logs (*.log.csv) found in "
                f"{[str(analysis.resolve(s)) for s in search]}: training curves skipped "
                "(run: python -m dac.train correction=closest)")
else:
    for run, g in logs.groupby("run"):
        print(f"{run}: {len(g)} rows, up to step {int(g['step'].max()):,} "
              f"({g['path'].iloc[0]})")

# %%
PANELS = [("episode_return", "Episode return", False),
          ("td_loss", "TD loss (Huber)", True),
          ("nmac_per_episode", "NMACs per episode", False),
          ("arrival_rate", "Arrival rate (per episode)", False),
          ("alert_fraction", "Alert fraction (non-COC steps)", False),
          ("epsilon", "Exploration ε", False)]
if not logs.empty:
    panels = [p for p in PANELS if p[0] in logs and logs[p[0]].notna().any()]
    ncol = 3
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False,
                             sharex=True)
    colors = plt.get_cmap("tab10").colors
    for k, (run, g) in enumerate(logs.groupby("run")):
        g = g.sort_values("step")
        window = max(1, len(g) // 25)
        for ax, (col, title, logy) in zip(axes.flat, panels, strict=False):
            y = g[col].astype(float)
            if y.notna().sum() == 0:
                continue
            if window > 1:
                ax.plot(g["step"], y, color=colors[k % 10], alpha=0.25, lw=0.8)
            ax.plot(g["step"], y.rolling(window, min_periods=1).mean(), color=colors[k % 10],
                    lw=1.8, label=run)
            ax.set_title(title)
            if logy and (y > 0).any():
                ax.set_yscale("log")
    for ax in axes[-1]:
        ax.set_xlabel("Environment steps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=min(3, len(labels)), title="trained network")
    fig.suptitle("Deep correction: training curves")
    fig.tight_layout()
    plotting.save_figure(fig, "training_curves", FIGURES)
