# Deep correction (SPEC section 3, paper "Deep Correction"): network input, training
# environment, correction reward and DQN. `closest.yaml` differs only in the encoding.
defaults:
  # the training environment (conf/correction/env): ring (the paper's) | airspace
  - env: ring
  - _self_
name: sector
# slot encoding of the network input: sector (closest intruder per 90 deg quadrant of
# relative bearing) | closest (4 nearest, nearest first)
encoding: sector
# intruders farther than this (m) are not in the network state (nor in Q_lo): the simulator's
sensing_range: ${sim.sensing_range}
# input scaling: rho / scale.rho, speeds / scale.speed, destination distances / scale.dest
# (angles are divided by 2pi, the heading error by pi)
scale: {rho: 1000.0, speed: 50.0, dest: 10000.0}
# correction weight during training: Q = (1 - w_c) Q_lo + w_c delta (evaluation has its own,
# cas.w_c)
w_c: 0.25
# what the DQN trains (the TD target and its epsilon-greedy act on it): weighted
# ((1 - w_c) Q_lo + w_c delta, as the authors' train.sh --weighted_correction_sum true) | sum
# (Q_lo + delta, w_c unused in training: the authors' default, train.jl
# weighted_correction_sum=false). The airspace flies the weighted sum either way (cas.w_c),
# as CASIM does (DeepQLearning.jl policy.jl get_action). Networks of `sum` are keyed apart;
# `weighted` keeps the key the networks had before this option.
target: weighted

# correction reward (SPEC 3): the pairwise MDP's terms (dac.table.mdp.PairwiseModel, with these
# weights; the closeness and NMAC terms averaged over the 4 slots) plus the correction's own
# destination terms, all divided by the pairwise normaliser of mdp.reward
reward:
  w_conflict: ${mdp.reward.w_conflict}
  w_a: 2.0                 # per (deg/s)^2 (SPEC: 2, the MDP's is 3)
  w_nmac: ${mdp.reward.w_nmac}
  w_rho: ${mdp.reward.w_rho}
  rho_nmac: ${mdp.reward.rho_nmac}   # m
  w_deviation: 0.8         # per degree of heading error to the destination
  w_digression: 50.0       # per metre the distance to the destination grew this step
  w_dest: 0.0              # on arrival

dqn:
  hidden: [64, 32, 32, 32, 32]
  dueling: true
  double_q: true
  # how the online network values s' for double Q: separate (s' alone, no gradient: the
  # backward sums half the rows) | joint (s and s' in one pass: the networks trained before
  # the 10-seed study's second run, with batch 512 every 16; dac.correction.dqn.CHOOSERS)
  chooser: separate
  lr: 1.0e-4
  adam_eps: 1.0e-8
  grad_clip: 10.0          # global gradient-norm clip
  huber_delta: 1.0
  discount: ${mdp.solver.discount}
  buffer_size: 300000
  prioritized: false       # proportional prioritized replay instead of uniform
  per_alpha: 0.6
  per_beta: 0.4
  per_eps: 1.0e-6
  total_steps: 2000000     # environment steps (summed over the n_envs environments)
  learning_starts: 100000
  # SPEC/authors: batch 64 every 2 steps. On 2 CPU cores an update is mostly per-op
  # overhead, so the default replays the same 32 samples per environment step as 64 every 2
  # in fewer, larger updates: 1024 every 32 steps (the learning curves of 512 every 16, 256
  # every 8 and 64 every 2 lie within the same spread: docs/figures/training_speed.png,
  # docs/figures/training_chooser.png)
  batch_size: 1024
  train_freq: 32           # one gradient update per this many environment steps
  target_update: 5000      # environment steps between target-network copies
  eps_start: 1.0
  eps_end: 0.01
  eps_fraction: 0.5        # epsilon decays linearly over this fraction of total_steps
  # torch threads for training (this machine has 2 cores shared with simulations)
  threads: 1
  log_every: 2000          # environment steps between rows of the training log
  checkpoint_every: 100000 # environment steps between partial checkpoints (0: never)
