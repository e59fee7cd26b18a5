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
# # Replay: VICASMulti and CorrectedClosest side by side on the same traffic
#
# `dac.replay` simulates both CAS on the same traffic (the traffic is drawn from the seed
# alone) and draws each step of the window: aircraft as arrows coloured by advisory, short
# trails, red rings where a pair is inside the NMAC radius, the clock and the counts (airborne,
# alerting, NMAC pair-steps so far, locked pairs now) in the corner. The same from the shell:
#
#     python -m dac.replay rate=40 seed=0 "replay.cas=[vicas_multi,corrected_closest]" \
#         replay.start_s=1200 replay.end_s=1500
#
# It needs the solved table and the closest-encoding network in the artifact cache
# (`python -m dac.solve`, `python -m dac.train correction=closest`); without them it says so
# and stops. Writes `replay_side_by_side.mp4` (or `.gif` without imageio-ffmpeg) and a still
# of the last frame, `replay_side_by_side.png`, into FIGURES.

# %% tags=["parameters"]
import os

from dac.core.config import paths

RESULTS = os.environ.get("DAC_RESULTS") or str(paths()["multirun"])   # not read here
FIGURES = os.environ.get("DAC_FIGURES") or str(paths()["figures"])
QUERY = None   # not used
# the artifact cache holding the table and the network (DAC_ARTIFACTS, else paths.artifacts)
ARTIFACTS = os.environ.get("DAC_ARTIFACTS") or str(paths()["artifacts"])
RATE = 40
SEED = 0
CAS = ["vicas_multi", "corrected_closest"]
START_S, END_S = 1200, 1500   # the window, s of the run
EVERY_STEPS = 2               # render every k-th step

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
from pathlib import Path

from IPython.display import Image, Video, display

from dac import replay
from dac.analysis import plotting

overrides = ["sim=airspace", f"rate={RATE}", f"seed={SEED}", "sim.progress=false",
             f"paths.artifacts={ARTIFACTS}"]
missing = [m for m in (replay.missing_artifacts(overrides + [f"cas={c}"]) for c in CAS) if m]
if missing:
    plotting.skip("replay skipped: " + "; ".join(missing))
else:
    out = Path(FIGURES) / "replay_side_by_side.mp4"
    if replay._format(out) == "gif":
        out = out.with_suffix(".gif")
    still = Path(FIGURES) / "replay_side_by_side.png"
    info = replay.replay(overrides, [f"replay.cas=[{','.join(CAS)}]", f"replay.start_s={START_S}",
                                     f"replay.end_s={END_S}", f"replay.every_steps={EVERY_STEPS}",
                                     f"replay.out={out}", f"replay.still={still}"])
    print(f"{info['frames']} frames: run {info['capture_s']:.1f} s, render "
          f"{info['render_s']:.1f} s wall ({info['render_cpu_s']:.1f} s CPU) -> {out}")
    if info["format"] == "mp4":
        display(Video(str(out), embed=True, html_attributes="controls loop muted"))
    else:
        display(Image(str(out)))
