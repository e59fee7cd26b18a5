# @package _global_
# The frontier experiment at smoke scale (coarse table, 300 s airspace runs, tiny grids, a
# smoke-trained correction; written out in full rather than on top of `frontier`, whose
# grids would merge into these): `python -m dac.frontier experiment=frontier_smoke` checks the
# whole chain in a few minutes. Its numbers are not results.
defaults:
  - smoke
  - _self_

study:
  name: frontier_smoke
  frontier:
    rates: [40, 5]
    seeds: [0, 1]
    tune_seeds: [100]
    grids:
      vicas_multi: {mdp.reward.w_conflict: [25.0, 50.0]}
      corrected_closest: {cas.w_c: [0.0, 0.05]}
      mvp: {cas.lookahead_s: [10.0, 20.0], cas.pz_margin: [1.2]}
    tuned: [vicas_multi, mvp]
    reference: {cas: corrected_closest, setting: {cas.w_c: 0.05}}
    tuned_table_rate: 40
    tuned_table_cas: [corrected_closest]
    casim_comparison: true
  train_seeds: 1
  encodings: [closest]
  wc_selection:
    values: [0.05]
    seeds: [100]
    rates: [40]
