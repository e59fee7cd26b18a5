# @package _global_
# Reward weights as a research knob (issue 13): a grid over the pairwise reward's range and
# conflict weights, three values each around the paper's (w_rho 250/500/1000, w_conflict
# 25/50/100; w_a 3 and w_nmac 7000 held), so the paper's (3, 50, 500, 7000) is the centre
# point; VICASMulti and VICASClosest at take-off rates 10 and 40, 3 traffic seeds:
# 9 tables x 2 CAS x 2 rates x 3 seeds = 108 airspace runs.
#
#   python -m dac.run -m experiment=reward_grid                          # the airspace grid
#   python -m dac.run -m experiment=reward_grid sim=alerts,slices rate=40 seed=0
#
# The second line adds the alert frequency and the policy slices of every weight setting
# (command-line values replace the preset's axes of the same key). The weights are the
# outermost axes, so the jobs sharing a table run one after another; each table is solved
# once (under the artifact lock, also with parallel launchers) and read from the cache after.
# The sweep is named (outputs/multirun/reward_grid): a rerun skips the finished cells.
sweep_id: reward_grid

hydra:
  sweeper:
    params:
      # floats, as in conf/mdp: an int 500 would key a second copy of the paper's table
      mdp.reward.w_rho: 250.0,500.0,1000.0
      mdp.reward.w_conflict: 25.0,50.0,100.0
      cas: vicas_multi,vicas_closest
      rate: 10,40
      seed: 0,1,2
