# @package _global_
# Does the verdict's ranking survive real surveillance? (issue 38, dac.sim.surveillance,
# docs/results/surveillance.md). Each CAS below flies the setting the verdict's rule chose for
# it on the verdict's held-out seeds at each budget below (nothing is tuned here), at each
# rate, under every surveillance level (conf/sim/surveillance) x share of unequipped flights,
# on the reported seeds, the same traffic for every cell of a seed:
#
#   python -m dac.publish restore verdict --runs       # the verdict's held-out rows, networks
#   python -m dac.robustness experiment=surveillance --plan
#   python -m dac.robustness experiment=surveillance 'study.surveillance.rates=[40]'
#
# into <paths.multirun>/surveillance/runs; table and figure "surveillance" into
# <paths.figures>/surveillance (dac.analysis.robustness: networks a random effect, paired by
# traffic seed with each budget's best CAS on the held-out seeds, Holm over the table).
sweep_id: surveillance
study:
  name: surveillance
  surveillance:
    # the verdict run whose held-out rows choose every setting (verdict.json, tune/)
    verdict: ${paths.multirun}/verdict
    rates: [40, 20, 60]
    # the verdict's budgets whose choices are flown: route 1.3 and 1.5 are where its ranking
    # turns at rate 40 (the correction lowest at 1.3, the tuned table at 1.5)
    budgets:
      route: [1.3, 1.5]
    # nocas flies as is (no knobs); the others at the verdict's choices
    cas: [nocas, vicas_multi, mvp, corrected_closest]
    levels: [ideal, adsb, degraded]
    unequipped: [0.0, 0.1, 0.3]
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    # the corrected CAS's networks (cas.train_seed; the verdict trained 0-4): a random effect
    networks: [0, 1, 2]
    # the stress test (every flight equipped, 2-7 aircraft) of one rate's choices under
    # every level, on its own seeds (each seed: conf/sim/stress.yaml's episodes per N)
    stress: {rate: 40, seeds: [0, 1, 2]}
    stages: [runs, stress, analysis]
  jobs: 2
