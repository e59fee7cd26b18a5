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
# torch device for networks: "cpu" or "cuda" (or "cuda:0"); CPU is the default.
device: cpu

paths:
  # Root of everything the study writes (git-ignored). Relative paths resolve against the
  # directory the command is started from; set DAC_OUTPUTS to move it.
  outputs: ${oc.env:DAC_OUTPUTS,outputs}
  artifacts: ${paths.outputs}/artifacts

hydra:
  run:
    dir: ${paths.outputs}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.outputs}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
