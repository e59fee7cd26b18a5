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
# # Surveillance and unequipped traffic: does the ranking hold?
#
# From the airspace rows of `experiment=surveillance` (dac.sim.surveillance): per rate,
# surveillance level and share of unequipped flights, each CAS's NMAC rate with its 95 %
# interval (networks as a random effect), its difference to VICASMulti paired by traffic
# seed with Holm's adjustment over the table, and whether the ranking is the one under ideal
# surveillance (`dac.analysis.robustness`). Table "surveillance", figure "surveillance".

# %% tags=["parameters"]
import os

from dac.core.config import paths

RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
QUERY = os.environ.get("DAC_QUERY") or None  # pandas query on the result rows, or None

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
from IPython.display import Markdown, display

from dac.analysis import plotting, robustness
from dac.analysis import summary as analysis

plotting.setup_plots()
raw = analysis.load_kind(RESULTS, "airspace", QUERY)
rows = robustness.tidy(raw) if not raw.empty else raw
if raw.empty or (set(rows["level"]) <= {"ideal"} and set(rows["unequipped"]) <= {0.0}):
    plotting.skip(f"no surveillance or equipage rows under {analysis.resolve(RESULTS)}: table "
                  "and figure 'surveillance' skipped "
                  "(run: python -m dac.run -m experiment=surveillance)")
else:
    table = robustness.table(rows)
    robustness.plot(table, FIGURES)
    view = table.assign(
        CAS=table["cas"].map(plotting.cas_label),
        NMAC=[plotting.fmt_pm(m, decimals=2) + f" [{lo:.2f}, {hi:.2f}]"
              for m, lo, hi in zip(table["mean"], table["lo"], table["hi"], strict=True)],
        vs_VICASMulti=[("" if d != d else f"{d:+.2f} [{a:+.2f}, {b:+.2f}]"
                        + (" *" if s else ""))
                       for d, a, b, s in zip(table["diff"], table["diff_lo"], table["diff_hi"],
                                             table["significant"], strict=True)])
    md = plotting.to_markdown(view[["rate", "level", "unequipped", "CAS", "NMAC",
                                    "vs_VICASMulti", "rank", "ranking_as_ideal"]])
    plotting.save_table(table, "surveillance", FIGURES, md)
    display(Markdown(md))
