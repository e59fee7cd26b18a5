# @package _global_
# CorrectedAttention trained in the airspace it flies (beyond the paper, issue 37): the
# attention encoder over the nearest sensed intruders (corrected_attention.yaml), its network
# trained by correction.env=airspace instead of the paper's ring. The ablation's fourth cell
# (see corrected_closest_airspace.yaml).
defaults:
  - corrected_attention
  - override /correction/env: airspace
  - _self_
cas:
  name: corrected_attention_airspace
  in_all: false
