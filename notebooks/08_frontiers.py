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
# # Safety-efficiency frontiers: is the deep correction still better than tuned baselines?
#
# From a frontier run (`python -m dac.frontier experiment=frontier`): every CAS flown over a
# grid of its knob (the table CAS: the reward's w_conflict at w_rho 500; the corrected CAS:
# cas.w_c; MVP: look-ahead x protected-zone margin) on the reported traffic seeds. Per
# take-off rate, each CAS's non-dominated settings form its frontier (lower NMAC rate and
# shorter route are better). The tuned baselines were chosen on held-out traffic seeds by the
# rule recorded in the run's `frontier.json` (fixed before the run), then read here on the
# reported seeds. The dominance table says, per rate, whether CAS a's frontier dominates CAS
# b's (every point of b's frontier weakly dominated by one of a's), with the z-score of the
# weakest of those dominations.

# %% tags=["parameters"]
import os
from pathlib import Path

from dac.core.config import paths

RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
# the frontier run's folder: DAC_FRONTIER, else <RESULTS>/frontier (its study.name)
FRONTIER = os.environ.get("DAC_FRONTIER") or str(Path(RESULTS) / "frontier")

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
from dac.analysis import pareto, plotting

if not (Path(FRONTIER) / "frontier.json").exists():
    plotting.skip(f"no frontier run under {FRONTIER}: figure 'frontier' skipped (run: python "
                  "-m dac.frontier experiment=frontier)")
    tables = {}
else:
    settings = pareto.load_settings(FRONTIER)
    print("tuning rule: per rate, among the settings of", settings["tuned"], "on seeds",
          settings["tune_seeds"], "those with mean route <= the reference",
          settings["reference"], "then the lowest mean NMAC rate")
    tables = pareto.report(FRONTIER, FIGURES)

# %% [markdown]
# ## Each CAS's frontier points, with their knobs

# %%
if tables:
    cols = ["mode", "rate", "cas", "knob", "nmac_paper", "nmac_paper_se", "route_len_norm",
            "route_len_norm_se", "n"]
    print(plotting.to_markdown(tables["frontier"][cols]))

# %% [markdown]
# ## Which frontier dominates which

# %%
if tables and not tables["dominance"].empty:
    d = tables["dominance"]
    print(plotting.to_markdown(d[d["dominates"]]))

# %% [markdown]
# ## The paper's comparison beside the fair one

# %%
if tables and not tables["comparison"].empty:
    c = tables["comparison"].copy()
    c["NMAC"] = [plotting.fmt_pm(v, s) for v, s in zip(c["nmac_paper"], c["nmac_paper_se"],
                                                       strict=True)]
    c["route"] = [plotting.fmt_pm(v, s) for v, s in zip(c["route_len_norm"],
                                                        c["route_len_norm_se"], strict=True)]
    print(plotting.to_markdown(c[["mode", "rate", "row", "knob", "NMAC", "route", "n"]]))
