# @package _global_
# The paper study in the authors' simulator mode alone: both CASIM behaviours on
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
study:
  name: paper_casim
  modes: [default]
  sims: [airspace]
