# The last measured wall times of the long work (docs/benchmarks.md): a command that is about
# to solve a Q table or train a correction network says how long it should take, scaled from
# these (dac.core.artifacts.expected_seconds: linear in the states or the steps). Read by
# that function alone, never composed into a run's config: no result or artifact key depends
# on it. Update it with docs/benchmarks.md when the figures are measured again.
solve:
  # `python -m dac.solve` (mdp=mid3): build + 162 sweeps, 11.3-12.0 s in 6 of 7 runs
  seconds: 12.0
  states: 336960
train:
  # `python -m dac.train` at the default (2M steps): closest 285-299 s, sector 299 s
  seconds: 299.0
  steps: 2000000
