# @package _global_
# The paper's settings: the mid3 table, full-length airspace runs, 10 seeds per cell. The
# model, simulator and training defaults are already the paper's; only the study's extent
# is set here.
study:
  name: paper
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  rates: [5, 10, 20, 40, 60]
  train_seeds: 3
  wc_selection:
    values: [0.02, 0.05, 0.1]
    seeds: [100, 101]
    rates: [20, 60]
  jobs: 2
