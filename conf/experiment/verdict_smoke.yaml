# @package _global_
# The verdict at smoke scale (coarse table, 300 s airspace runs, tiny knob spaces, smoke-trained
# networks, 2 networks; written out in full rather than on top of `verdict`, whose grids would
# merge into these): `python -m dac.frontier experiment=verdict_smoke` checks the whole chain
# (train, tune, report, the budget table and figure) in a few minutes. Its numbers are not
# results.
defaults:
  - smoke
  - _self_

study:
  name: verdict_smoke
  verdict:
    rates: [40, 5]
    seeds: [0, 1, 2]
    tune_seeds: [100]
    networks: [0, 1]
    tune_networks: [0]
    grids:
      vicas_multi: {mdp.reward.w_conflict: [50.0, 250.0]}
      corrected_closest:
        mdp.reward.w_conflict: [50.0, 250.0]
        cas.w_c: [0.0, 0.05]
      mvp: {cas.lookahead_s: [10.0, 20.0], cas.pz_margin: [1.2]}
    route_budgets: [1.1, 1.3, 2.0]
    nmac_budgets:
      40: [5.0, 20.0]
      5: [1.0, 5.0]
    paper_settings:
      vicas_multi: {mdp.reward.w_conflict: 50.0}
      corrected_closest: {mdp.reward.w_conflict: 50.0, cas.w_c: 0.05}
      mvp: {cas.lookahead_s: 10.0, cas.pz_margin: 1.2}
    estimate:
      run_s: {40: 1.0, 5: 0.5}
      network_s: 30.0
      command_s: 15.0
  train_seeds: 2
  encodings: [closest]
  jobs: 2
