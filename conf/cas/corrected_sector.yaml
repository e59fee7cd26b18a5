# @package _global_
# CorrectedSector: VICASMulti plus the deep correction trained with the sector encoding
# (closest intruder per 90 deg quadrant of relative bearing). Everything else: _corrected.yaml.
defaults:
  - _corrected
  - override /correction: sector
  - _self_
cas:
  name: corrected_sector
  encoding: sector
