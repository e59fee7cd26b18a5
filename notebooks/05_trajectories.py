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
# # Trajectory samples of a three-aircraft encounter (figure "traj")
#
# From the trajectories parquet files (`sim=trajectories`): a scripted encounter in which No
# CAS gives an NMAC, flown by every aircraft with each CAS. One panel per CAS: each
# aircraft's path (start: circle, end: triangle), the steps with a non-COC advisory marked,
# the minimum separation and whether an NMAC happened in the title.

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

from dac.analysis import plotting
from dac.analysis import summary as analysis

plotting.setup_plots()
raw = analysis.load_kind(RESULTS, "trajectories", QUERY)
if raw.empty:
    plotting.skip(f"no trajectory results found under {analysis.resolve(RESULTS)}: figure 'traj' "
                "skipped (run: python -m dac.run -m sim=trajectories cas=all)")
else:
    print(f"{len(raw)} rows: CAS {sorted(raw['label'].unique())}, "
          f"{raw['aircraft'].nunique()} aircraft")


# %%
def pairwise_min_sep(g: pd.DataFrame) -> tuple[float, float]:
    """(minimum separation between any two aircraft, time of it) from the positions."""
    best, when = np.inf, np.nan
    for t, s in g.groupby("t"):
        xy = s[["x", "y"]].to_numpy(float)
        if len(xy) < 2:
            continue
        d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
        d[np.diag_indices(len(xy))] = np.inf
        if d.min() < best:
            best, when = float(d.min()), float(t)
    return best, when


if not raw.empty:
    labels = plotting.ordered(raw)
    n = len(labels)
    ncol = min(n, 3)
    nrow = int(np.ceil(n / ncol))
    # each panel its own axes (equal aspect): a shared scale shrinks the encounters that
    # stay near the start to a small cluster beside the one that flies far away
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 4.6 * nrow), squeeze=False)
    ac_colors = plt.get_cmap("tab10").colors
    rows = []
    for ax, (cas, label) in zip(axes.flat, labels, strict=False):
        g = raw[raw["label"] == label].sort_values(["aircraft", "t"])
        d_min, t_min = pairwise_min_sep(g)
        nmac = bool(g["nmac"].iloc[0]) if "nmac" in g else d_min < 150.0
        for k, (a, s) in enumerate(g.groupby("aircraft")):
            c = ac_colors[k % len(ac_colors)]
            ax.plot(s["x"], s["y"], color=c, lw=1.8, label=f"aircraft {a}")
            ax.plot(s["x"].iloc[0], s["y"].iloc[0], "o", color=c, ms=7)
            dx, dy = np.diff(s["x"].to_numpy()), np.diff(s["y"].to_numpy())
            moved = np.flatnonzero(np.hypot(dx, dy) > 1e-6)
            if moved.size:  # the last move's direction (arrived aircraft stand still)
                ang = np.degrees(np.arctan2(dy[moved[-1]], dx[moved[-1]])) - 90
                ax.plot(s["x"].iloc[-1], s["y"].iloc[-1], marker=(3, 0, ang), color=c, ms=9)
            if "advisory" in s:
                alert = s[(s["advisory"] >= 0) & (s["advisory"] != 5)]
                ax.plot(alert["x"], alert["y"], ".", color="black", ms=3.5, alpha=0.6)
        if np.isfinite(t_min):
            at = g[g["t"] == t_min]
            ax.plot(at["x"], at["y"], "x", color="red" if nmac else "0.3", ms=9, mew=2)
        flown = sum(float(np.hypot(np.diff(s["x"]), np.diff(s["y"])).sum())
                    for _, s in g.groupby("aircraft"))
        rows.append({"cas": cas, "label": label, "min_sep_m": d_min, "t_min_sep_s": t_min,
                     "nmac": nmac, "path_length_m": flown,
                     "alert_steps": int(((g["advisory"] >= 0) & (g["advisory"] != 5)).sum())
                     if "advisory" in g else np.nan})
        ax.set_title(f"{label}\nmin sep {d_min:.0f} m" + (" — NMAC" if nmac else ""),
                     color="red" if nmac else "black", fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.margins(0.08)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    handles, lbls = axes.flat[0].get_legend_handles_labels()
    handles += [plt.Line2D([], [], color="black", marker=".", ls="none"),
                plt.Line2D([], [], color="red", marker="x", ls="none", mew=2)]
    lbls += ["non-COC advisory", "closest approach (red: NMAC)"]
    fig.legend(handles, lbls, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Trajectories of a three-aircraft encounter (each panel on its own scale)")
    fig.tight_layout()
    plotting.save_figure(fig, "trajectories", FIGURES)
    plotting.save_table(pd.DataFrame(rows), "trajectories", FIGURES)
