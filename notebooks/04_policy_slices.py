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
# # Policy slices (figure "slices")
#
# From the slices parquet files (`sim=slices`): a four-aircraft encounter with fixed headings,
# the ownship and two intruders fixed; the heat map is the advisory the ownship's CAS issues
# for every position of the free intruder. One column per CAS, one row per slice scenario.
# The fixed aircraft (from the config stored in each file) are drawn with their headings.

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
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.patches import Circle, Patch

from dac.analysis import plotting, results
from dac.analysis import summary as analysis

plotting.setup_plots()
raw = analysis.load_kind(RESULTS, "slices", QUERY)
if raw.empty:
    plotting.skip(f"no slice results found under {analysis.resolve(RESULTS)}: figure 'slices' "
                "skipped (run: python -m dac.run -m sim=slices cas=all)")
else:
    print(f"{len(raw)} cells: CAS {sorted(raw['label'].unique())}")

# %%
# advisory colours: strong right dark red ... strong left dark blue, COC white
ADV_COLORS = ["#8b0000", "#f08060", "#f2e394", "#7fb3e6", "#08306b", "#ffffff"]
cmap = ListedColormap(ADV_COLORS)
norm = BoundaryNorm(np.arange(-0.5, 6.5), cmap.N)


def fixed_aircraft(path):
    """(ownship, intruders, free heading deg, sensing range) from a file's stored config."""
    cfg = results.read_config(path)
    try:
        sim = cfg.sim
        own = (float(sim.ownship.x), float(sim.ownship.y), float(sim.ownship.heading_deg))
        ints = [(float(a.x), float(a.y), float(a.heading_deg)) for a in sim.intruders]
        free = float(sim.free_intruder_heading_deg)
        rng = float(sim.get("sensing_range", 1000.0))
        return own, ints, free, rng
    except Exception:
        return None


def draw_aircraft(ax, x, y, heading_deg, color, length=220.0):
    h = np.deg2rad(heading_deg)
    ax.annotate("", xy=(x + length * np.cos(h), y + length * np.sin(h)), xytext=(x, y),
                arrowprops=dict(arrowstyle="-|>", color=color, lw=2.0, mutation_scale=14))
    ax.plot(x, y, "o", color=color, ms=7, mec="white", mew=1.0)


if not raw.empty:
    if "variant" in raw and raw["variant"].nunique() > 1:
        raw["scenario"] = raw["variant"]
    else:
        raw["scenario"] = ""
    # the CAS name without the variant (the rows carry the scenario)
    raw["cas_label"] = raw["cas"].map(plotting.cas_label)
    if set(raw["cas"]) - {"nocas"}:
        raw = raw[raw["cas"] != "nocas"]  # No CAS never alerts: nothing to see
    cas_list = [c for c, _ in plotting.ordered(raw.drop_duplicates("cas"))]
    scenarios = sorted(raw["scenario"].unique())
    ncol, nrow = len(cas_list), len(scenarios)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol + 1.6, 3.6 * nrow + 0.6),
                             squeeze=False, sharex=True, sharey=True)
    for i, sc in enumerate(scenarios):
        for j, cas in enumerate(cas_list):
            ax = axes[i, j]
            g = raw[(raw["scenario"] == sc) & (raw["cas"] == cas)]
            if g.empty:
                ax.set_visible(False)
                continue
            grid = g.pivot_table(index="y", columns="x", values="advisory", aggfunc="first")
            ax.pcolormesh(grid.columns, grid.index, grid.to_numpy(float), cmap=cmap, norm=norm,
                          shading="nearest", rasterized=True)
            geo = fixed_aircraft(g["path"].iloc[0])
            if geo is not None:
                own, ints, free, rng = geo
                draw_aircraft(ax, *own, color="black")
                for a in ints:
                    draw_aircraft(ax, *a, color="#2ca02c")
                ax.add_patch(Circle(own[:2], rng, fill=False, ls="--", lw=0.8, color="0.4"))
                ax.text(0.02, 0.02, f"free intruder heading {free:g}°", fontsize=7.5,
                        transform=ax.transAxes, color="0.2")
            ax.set_aspect("equal")
            ax.set_title(plotting.cas_label(cas) + (f"\n[{sc}]" if sc else ""), fontsize=10)
            if i == nrow - 1:
                ax.set_xlabel("free intruder x (m)")
            if j == 0:
                ax.set_ylabel("free intruder y (m)")
            ax.grid(False)
    handles = [Patch(facecolor=c, edgecolor="0.3", label=a)
               for a, c in zip(plotting.ACTION_NAMES, ADV_COLORS, strict=True)]
    handles += [plt.Line2D([], [], color="black", marker="o", ls="none", label="ownship"),
                plt.Line2D([], [], color="#2ca02c", marker="o", ls="none",
                           label="fixed intruders"),
                plt.Line2D([], [], color="0.4", ls="--", label="sensing range")]
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5),
               title="advisory to the ownship")
    fig.suptitle("Policy slices: the ownship's advisory vs the free intruder's position")
    fig.tight_layout()
    plotting.save_figure(fig, "policy_slices", FIGURES)
