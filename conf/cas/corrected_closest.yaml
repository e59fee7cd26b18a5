# @package _global_
# CorrectedClosest: VICASMulti plus the deep correction trained with the closest encoding
# (the 4 nearest intruders, nearest first). Everything else: _corrected.yaml.
defaults:
  - _corrected
  - override /correction: closest
  - _self_
cas:
  name: corrected_closest
  encoding: closest
