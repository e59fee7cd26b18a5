# @package _global_
# Shared base of the corrected CAS (corrected_sector, corrected_closest): VICASMulti (max-min)
# plus the deep correction, SPEC section 3. Each option sets its name and encoding and selects
# the matching correction config; the trained network (an artifact keyed by the correction,
# mdp and steering configs and the training seed) is loaded, or trained once if missing.
cas:
  # the factory (dac.cas.base.make_cas calls it with the composed config)
  _target_: dac.correction.policy.corrected_cas
  # correction weight at evaluation, separate from correction.w_c (training): the policy is
  # argmax_a (1 - w_c) Q_lo + w_c delta; a number in [0, 1], or `training`: the weight
  # stored with the flown network (its correction.w_c). The authors' airspace runs (CASIM)
  # flew the network's training weight (CAS_module.jl: correction_weight =
  # policy.env.correction_weight; 0.25 in their train.sh), which is the CASIM mode's default
  # (study.mode_overrides.casim); only their Evaluation scripts flew 0.005 to 0.09. In our
  # mode `python -m dac.study` chooses it by a sweep on held-out traffic seeds
  # (study.wc_selection) and passes the choice as cas.w_c.
  w_c: 0.05
  # seed of the training run whose network is flown (the top-level seed is the traffic's);
  # the study sweeps it over study.train_seeds
  train_seed: 0
  # Q_lo fused over: slots (the 4 encoded intruders, as the authors' lowfi_values) | all
  # (every sensed intruder, so that w_c = 0 is exactly VICASMulti)
  q_lo: slots
  # train the network now if its artifact is missing (false: fail, naming the command)
  train_if_missing: true
  # an aircraft that senses no intruder gets COC (the CAS interface), whatever the network
  coc_when_clear: true
  # torch threads for the network's forward pass (1: faster than more for this small net)
  threads: 1
  # How the step is computed follows the top-level `backend`: numba (the default) flies the
  # compiled step of dac.correction.kernels (sensing, slots, input, Q_lo: the numpy
  # reference's advisories bit for bit, so the result keys are unchanged); numpy flies the
  # numpy reference (the numpy encoding over the table's lookups and the k-d tree's pairs).
  # The network's forward: numba (the default) is the compiled float32 forward (one sgemm
  # per layer, dac.correction.kernels.mlp_forward), about 2x cheaper per flight hour at rates
  # 20-60 than torch's; its values are torch's to float32 rounding, so an advisory can differ
  # where the two best corrected values are within ~1e-6 (under 1 % of the states of a dense
  # airspace; tests/test_correction_kernels.py). torch: the network module's own forward, the
  # reference, and what every corrected result before this key flew: at torch the key is left
  # out of the result key (dac.analysis.results.DEFAULT_FREE_KEYS), so those keep theirs
  # (docs/reproduce/benchmarks.md "Corrected CAS step").
  forward: numba
