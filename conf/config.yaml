# Root config of the dac study. Every number lives under conf/; code reads it from here.
defaults:
  - mdp: mid3
  - correction: closest
  - cas: vicas_multi
  - sim: airspace
  - _self_
  - experiment: null
  # a multirun runs one job per core (joblib, hydra.launcher.n_jobs: -1 = every core); joblib
  # caps each worker's OMP/MKL/OpenBLAS/NUMBA threads at cores // n_jobs, so jobs do not
  # oversubscribe. Another launcher on the command line replaces it (hydra/launcher=basic).
  - override hydra/launcher: joblib

# Take-off rate of the airspace experiment, flights per km^2 per hour (swept: rate=5,10,20,40,60).
rate: 20
# Master seed of a run (traffic, episodes, training).
seed: 0
# Compute backend of the Q-table lookups (airspace, stress, training environments), of the
# pairs' relative states in the airspace and stress runs (dac.sim.traffic.observe, the same
# arrays bit for bit either way) and of the table build: "numba" (compiled kernels in
# dac.table.kernels) or "numpy" (the plain reference path; both give the same advisories and tables
# up to float rounding).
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
  # every CAS option but those marked `cas.in_all: false` (corrected_attention, not yet
  # trained at full size: name it to fly it), or a list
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
  # render the figures (dac.report) as the last stage (false: stop after the sweeps, as the
  # frontier experiment's tuned-table study does)
  report: true
  # the airspace sweeps write a time series per run, one row every this many seconds
  # (sim.timeseries.every_s; 0 = off)
  timeseries_every_s: 10
  # simulator modes of the airspace sweep: "default" (ours) into <study.name>/airspace,
  # any other mode into <study.name>/airspace_<mode>, with that mode's overrides below
  # (the other experiments do not depend on them and run once, in the first mode)
  modes: [default]
  mode_overrides:
    default: []
    # the authors' simulator behaviours (conf/sim/airspace.yaml, casim), and their corrected
    # CAS's flown weight: the network's training weight (cas.w_c=training, no selection; a
    # mode's cas.* overrides go to the corrected CAS's sweeps alone)
    casim: [sim.casim.shared_sensor=true, sim.casim.unwrapped_heading_error=true,
            sim.casim.dest_scale=route, cas.w_c=training]

# Name of a multirun sweep: its folder is outputs/multirun/<sweep_id>; running the same sweep
# again with the same sweep_id skips the cells whose parquet is complete. Left at this
# default, `dac.run -m` names the sweep `sweep-<hash of its sorted overrides>` instead
# (hydra_plugins.dac_sweeper.sweeper.default_sweep_id), so the same command typed twice
# resumes the same sweep.
sweep_id: ${now:%Y-%m-%d_%H-%M-%S}
# Fly a cell again even where its result is complete (a single run's result anywhere under
# paths.outputs, a multirun cell's in its sweep folder); `--force` on the command line sets it.
force: false

paths:
  # Root of everything the study writes (git-ignored): `outputs/` of the project, or
  # DAC_OUTPUTS. A relative path resolves against the project root, never the current
  # folder (`dac.path`), so every command and notebook finds the same files.
  outputs: ${dac.path:${oc.env:DAC_OUTPUTS,outputs}}
  # content-addressed cache of solved tables and trained networks
  artifacts: ${paths.outputs}/artifacts
  # multirun sweeps, one folder per sweep_id (a study's: <study.name>/<sim>)
  multirun: ${paths.outputs}/multirun
  # figures and tables of dac.report
  figures: ${paths.outputs}/figures

hydra:
  run:
    # a single run: date, time, the cell (experiment, CAS, rate, seed) and a per-process
    # token, so two runs started in the same second never share a folder
    dir: ${paths.outputs}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${sim.name}_${cas.name}_rate${rate}_seed${seed}_${dac.unique:}
  sweep:
    dir: ${paths.multirun}/${sweep_id}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        # settings that do not change a result stay out of the cell folder names: the
        # non-result keys of dac.core.config.NON_RESULT_KEYS (a test checks the two agree)
        exclude_keys: [sweep_id, force, experiment, hydra/launcher, hydra.launcher.n_jobs,
                       paths.outputs, paths.artifacts, paths.multirun, paths.figures,
                       device, sim.progress, sim.threads, mdp.solver.threads, correction.dqn.threads,
                       cas.threads, study.name, study.seeds, study.rates, study.cas,
                       study.sims, study.encodings, study.jobs, study.modes,
                       study.train_seeds, study.report, study.wc_selection.values,
                       study.wc_selection.seeds,
                       study.wc_selection.rates, study.wc_selection.metric,
                       study.mode_overrides.default, study.mode_overrides.casim,
                       mdp.solver.chunk_states, correction.dqn.log_every,
                       correction.dqn.checkpoint_every, cas.train_if_missing, sim.timeseries.every_s,
                       cas._target_, study.timeseries_every_s]
