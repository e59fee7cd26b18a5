# @package _global_
# CorrectedClosest trained in the airspace it flies (beyond the paper, issue 37): the closest
# encoding (the 4 nearest intruders) as corrected_closest, its network trained by
# correction.env=airspace (conf/correction/env/airspace.yaml: every aircraft of the simulator
# flying the one network, every aircraft-step a transition) instead of the paper's ring. One
# cell of the ablation training environment (ring | airspace) x encoder (closest | attention):
# corrected_closest, corrected_closest_airspace, corrected_attention,
# corrected_attention_airspace. Everything else: corrected_closest.yaml.
defaults:
  - corrected_closest
  - override /correction/env: airspace
  - _self_
cas:
  name: corrected_closest_airspace
  # not in `cas=all` nor `study.cas: all` until its networks are trained and compared
  in_all: false
