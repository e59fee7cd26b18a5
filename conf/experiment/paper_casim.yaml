# @package _global_
# The paper study in the authors' simulator mode alone: the CASIM behaviours on
# (conf/sim/airspace.yaml casim; README "Why the paper's low-density numbers differ"), the
# airspace sweep only (the other experiments do not depend on them), in its own folder
# outputs/multirun/paper_casim. `experiment=paper` runs this mode beside ours.
defaults:
  - paper
  - _self_
sim:
  casim:
    shared_sensor: true
    unwrapped_heading_error: true
    dest_scale: route
study:
  name: paper_casim
  modes: [default]
  sims: [airspace]
  # this preset's one mode is the authors': its corrected CAS fly the networks' training
  # weight (as study.mode_overrides.casim), so no w_c selection runs
  mode_overrides:
    default: [cas.w_c=training]
