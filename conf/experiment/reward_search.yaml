# @package _global_
# Multi-objective search over the reward weights (issue 13), with Hydra's Optuna sweeper
# (`pip install -e .[search]`):
#
#   python -m dac.run -m hydra/sweeper=optuna experiment=reward_search
#   python -m dac.run -m experiment=reward_search cas=vicas_closest rate=10 hydra.sweeper.n_trials=40
#
# Each trial solves the table of its weights (cached by the weights) and runs the airspace
# experiment once per traffic seed of `search.seeds`, one after another in the job; the job
# writes their rows (one per seed) to its airspace.parquet and returns the mean over the seeds
# of each `search.objectives` value, which the sweeper minimises. The study lives in an
# sqlite storage in the sweep folder (outputs/multirun/reward_search/<cas>_rate<rate>/), so
# running the same command again continues it; after each sweep its trial table (every
# trial: weights, objective means, Pareto flag) is written beside it as trials.parquet.
# Trial 0 of a new study is the config's own weights (the paper's), for comparison.
defaults:
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

rate: 40

search:
  # traffic seeds every trial runs (its objectives are their means)
  seeds: [0, 1, 2]
  # result columns minimised, in the order of hydra.sweeper.direction
  objectives: [nmac_paper, route_len_norm]
  # trial 0 of a new study: the searched keys at their config values (the paper's weights)
  start_at_config: true
  # trial-table columns: name -> config key (a searched key takes the trial's value)
  columns:
    cas: cas.name
    rate: rate
    duration_s: sim.duration_s
    w_a: mdp.reward.w_a
    w_conflict: mdp.reward.w_conflict
    w_nmac: mdp.reward.w_nmac
    w_rho: mdp.reward.w_rho

sweep_id: reward_search/${cas.name}_rate${rate}

hydra:
  sweeper:
    # Hydra's Optuna sweeper, plus the storage folder and the trial table (dac.analysis.search)
    _target_: hydra_plugins.dac_optuna_sweeper.sweeper.TrialTableOptunaSweeper
    direction: [minimize, minimize]
    study_name: ${sweep_id}
    storage: sqlite:///${hydra.sweep.dir}/optuna.db
    n_trials: 20
    # trials per batch (1: each trial is sampled knowing every earlier one)
    n_jobs: 1
    sampler:
      seed: 0
      n_startup_trials: 5
    params:
      mdp.reward.w_rho: tag(log, interval(100, 2500))
      mdp.reward.w_conflict: tag(log, interval(5, 500))
