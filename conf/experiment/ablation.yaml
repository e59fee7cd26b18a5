# @package _global_
# The ablation of issue 37: can a learned correction beat the tuned table, and which change
# carries it, the training environment (the paper's ring | the airspace it flies) or the
# encoder (the 4 closest intruders | attention over the 8 nearest)? The four corrected CAS
# of that 2 x 2 beside VICASMulti over its whole knob space, by the verdict's rule and
# statistics (experiment=verdict: the same budgets, held-out and reported seeds, networks
# 0-4 with 0-1 for the tuning, Holm over the table):
#
#   python -m dac.frontier experiment=ablation --plan
#   python -m dac.frontier experiment=ablation 'study.verdict.stages=[train]'   # 15 networks
#   python -m dac.frontier experiment=ablation 'study.verdict.rates=[40]'
#
# into <paths.multirun>/ablation/{tune,report}, tables and figure into <paths.figures>/ablation.
# One table for every corrected CAS, w_conflict 250 (the verdict's CorrectedClosest choice
# at rate 40 within route 1.3, and the frontier run's table), x the verdict's w_c grid: the
# verdict's four tables x 15 new networks would be 60 networks, about 10 h of training here.
# NOT YET RUN.
defaults:
  - verdict
  - _self_
study:
  name: ablation
  verdict:
    rates: [40, 20, 60]
    fly: [vicas_multi, corrected_closest, corrected_attention, corrected_closest_airspace,
          corrected_attention_airspace]
    grids:
      corrected_closest:
        mdp.reward.w_conflict: [250.0]
        cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
      corrected_attention:
        mdp.reward.w_conflict: [250.0]
        cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
      corrected_closest_airspace:
        mdp.reward.w_conflict: [250.0]
        cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
      corrected_attention_airspace:
        mdp.reward.w_conflict: [250.0]
        cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
    # the paper's settings are the verdict's to fly, not the ablation's
    paper_settings: null
