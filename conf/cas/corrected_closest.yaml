# @package _global_
# CorrectedClosest: VICASMulti (max-min) plus the deep correction trained with the closest encoding
# (the 4 nearest intruders, nearest first), SPEC section 3. Global package so that it can select the matching
# correction config; the trained network (an artifact keyed by the correction and mdp
# configs and the training seed) is loaded, or trained once if missing.
defaults:
  - override /correction: closest
cas:
  name: corrected_closest
  encoding: closest
  # correction weight at evaluation, separate from correction.w_c (training): the policy is
  # argmax_a (1 - w_c) Q_lo + w_c delta. The paper's authors flew 0.005 to 0.09; our sweep
  # (0.02, 0.05, 0.1, 0.25 at rates 40, 60) found 0.02-0.05 safest, 0.25 the shortest routes.
  w_c: 0.05
  # seed of the training run whose network is flown (the top-level seed is the traffic's)
  train_seed: 0
  # train the network now if its artifact is missing (false: fail, naming the command)
  train_if_missing: true
  # an aircraft that senses no intruder gets COC (the CAS interface), whatever the network
  coc_when_clear: true
  # torch threads for the network's forward pass (1: faster than more for this small net)
  threads: 1
