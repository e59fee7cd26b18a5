# @package _global_
# A deep-correction training small enough for tests and CI: the coarse Q table, few
# environments, a few thousand steps (well under a minute).
defaults:
  - override /mdp: small

correction:
  env:
    n_envs: 4
    max_steps: 200
  dqn:
    total_steps: 3000
    learning_starts: 500
    buffer_size: 5000
    target_update: 500
    log_every: 200
    checkpoint_every: 0
