# @package _global_
# The whole study in a few minutes: the coarse table, short airspace runs, few stress
# episodes, a smoke-trained correction. Values that differ from the paper's only.
defaults:
  - override /mdp: small

# Shorter runs of every experiment. The keys of all five sims sit together here (each sim
# reads its own and ignores the others'), so `experiment=smoke` shrinks whichever sim runs.
sim:
  progress: false
  duration_s: 300.0        # airspace
  n_initial: 40            # airspace
  episodes: 40             # stress
  batch_episodes: 40       # stress
  n_aircraft: [2, 4]       # stress
  samples: 200             # alerts
  n_intruders: [1, 2, 4]   # alerts
  cells: 21                # slices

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

study:
  name: smoke
  seeds: [0, 1]
  rates: [5, 60]
  train_seeds: 1
  wc_selection:
    values: [0.05, 0.25]
    seeds: [100]
    rates: [60]
  jobs: 2
