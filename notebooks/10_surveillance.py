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
# # Surveillance and unequipped traffic: does the verdict's ranking hold?
#
# From the airspace rows of `python -m dac.robustness experiment=surveillance`
# (dac.sim.surveillance): each CAS at the setting the verdict's rule chose for it on the
# verdict's held-out seeds, per route budget, rate, surveillance level and share of
# unequipped flights; its NMAC rate with its 95 % interval (networks as a random effect), its
# difference to the budget's best CAS on the held-out seeds paired by traffic seed with
# Holm's adjustment over the table, and whether the ranking is the one under ideal
# surveillance (`dac.analysis.robustness`). Without the run's record (surveillance.json) the
# rows are compared with VICASMulti. Table "surveillance", figure "surveillance".

# %% tags=["parameters"]
import os

from dac.core.config import paths

RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
QUERY = os.environ.get("DAC_QUERY") or None  # pandas query on the result rows, or None

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
import json
from pathlib import Path

import pandas as pd
from IPython.display import Markdown, display

from dac.analysis import plotting, robustness
from dac.analysis import summary as analysis

plotting.setup_plots()
record = Path(RESULTS) / "surveillance" / "surveillance.json"
record = json.loads(record.read_text()) if record.exists() else None
source = Path(RESULTS) / "surveillance" / "runs" if record else RESULTS
raw = analysis.load_kind(source, "airspace", QUERY)
rows = robustness.tidy(raw) if not raw.empty else raw
if raw.empty or (set(rows["level"]) <= {"ideal"} and set(rows["unequipped"]) <= {0.0}):
    plotting.skip(f"no surveillance or equipage rows under {analysis.resolve(RESULTS)}: table "
                  "and figure 'surveillance' skipped "
                  "(run: python -m dac.robustness experiment=surveillance)")
else:
    table = (robustness.verdict_table(raw, record["verdict_grids"],
                                      pd.DataFrame(record["choices"]))
             if record else robustness.table(rows))
    robustness.plot(table, FIGURES)
    md = robustness.markdown(table)
    plotting.save_table(table, "surveillance", FIGURES, md)
    display(Markdown(md))
