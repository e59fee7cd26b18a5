# Root config of the dac study. Every number lives under conf/; code reads it from here.
defaults:
  - mdp: mid3
  - correction: closest
  - cas: vicas_multi
  - sim: airspace
  - _self_
  - experiment: null

# Take-off rate of the airspace experiment, flights per km^2 per hour (swept: rate=5,10,20,40,60).
rate: 20
# Master seed of a run (traffic, episodes, training).
seed: 0
# Compute backend of the Q-table lookups (airspace, stress, training environments) and of the
# table build: "numba" (compiled kernels in dac.kernels) or "numpy" (the plain reference path;
# both give the same advisories and tables up to float rounding).
backend: numba
# torch device for networks: "cpu" or "cuda" (or "cuda:0"); CPU is the default.
device: cpu

# What `python -m dac.study` runs (experiment presets change it): sweep name (its folder
# under outputs/multirun, so a rerun resumes it), seeds and take-off rates of the airspace
# sweep, CAS options ("all" = every option of conf/cas), experiments, parallel jobs.
study:
  name: default
  seeds: [0, 1, 2]
  rates: [5, 10, 20, 40, 60]
  cas: all
  sims: [airspace, stress, alerts, slices, trajectories]
  encodings: [sector, closest]
  # correction networks trained per encoding (training seeds 0..train_seeds-1); every
  # corrected CAS flies with each (cas.train_seed is a sweep axis), so its rows are
  # mean +/- s.e. over networks x traffic seeds
  train_seeds: 1
  # the evaluation weight cas.w_c of each corrected CAS, chosen by an airspace sweep on
  # traffic seeds held out from study.seeds: the value with the lowest mean `metric` over
  # `rates`, seeds and networks (written to outputs/multirun/<study.name>/wc_selection.json)
  wc_selection:
    values: [0.02, 0.05, 0.1]
    seeds: [100, 101]
    rates: [20, 60]
    metric: nmac_paper
  jobs: 2

# Name of a multirun sweep: its folder is outputs/multirun/<sweep_id>; running the same sweep
# again with the same sweep_id skips the cells whose parquet is complete.
sweep_id: ${now:%Y-%m-%d_%H-%M-%S}

paths:
  # Root of everything the study writes (git-ignored). Relative paths resolve against the
  # directory the command is started from; set DAC_OUTPUTS to move it.
  outputs: ${oc.env:DAC_OUTPUTS,outputs}
  artifacts: ${paths.outputs}/artifacts

hydra:
  run:
    dir: ${paths.outputs}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.outputs}/multirun/${sweep_id}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [sweep_id, experiment, hydra/launcher, hydra.launcher.n_jobs, paths.outputs]
