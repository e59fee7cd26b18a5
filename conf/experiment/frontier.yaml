# @package _global_
# Safety-efficiency frontiers (README "Fair comparison"): every CAS over a grid of its knob,
# at every take-off rate, on the reported traffic seeds; the tuned baselines chosen on
# held-out traffic seeds by the rule below (fixed before the run), then reported on the
# reported seeds; the corrections retrained on the tuned table. Run it with
#
#   python -m dac.frontier experiment=frontier          # resumable; `--plan` prints its size
#
# into <paths.multirun>/frontier/{grid,tune,tuned_table}; the analysis (frontier.csv,
# dominance.csv, tuned.csv, comparison.csv and frontier.png) into <paths.figures>/frontier.
study:
  name: frontier
  frontier:
    # the rates in the order they run: 20 and 40 (where the question is) first, the cells that
    # gridlock (60) last, so a partial run already answers at 20 and 40
    rates: [20, 40, 10, 5, 60]
    seeds: [0, 1, 2]            # reported
    tune_seeds: [100, 101]      # held out: the tuned settings are chosen on these
    # the knob grid of each CAS: {dotted key: values}; every value is passed explicitly, so
    # every row names its setting. The table CAS: w_conflict / w_rho over a log grid of
    # ratios 0.03..3 (w_rho held at the paper's 500; the paper's w_conflict 50 = ratio 0.1);
    # floats, as in conf/mdp (an int would key a second copy of the same table)
    grids:
      vicas_multi: {mdp.reward.w_conflict: [15.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1500.0]}
      vicas_closest: {mdp.reward.w_conflict: [15.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1500.0]}
      vicas_sum: {mdp.reward.w_conflict: [15.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1500.0]}
      # w_c = 0 is the correction's Q_lo alone
      corrected_closest: {cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]}
      corrected_sector: {cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]}
      mvp: {cas.lookahead_s: [10.0, 20.0, 40.0, 60.0], cas.pz_margin: [1.0, 1.2, 1.5]}
    # the knob grids fly the first network of each corrected CAS; the chosen points all
    # `study.train_seeds` networks
    # The tuning rule, fixed before the run: per rate, among the settings of each tuned CAS
    # flown on tune_seeds, those whose mean route length is at most the reference's (the
    # reference CAS at its reference setting on the same seeds); of these the lowest mean NMAC
    # rate (ties: the shorter route); where none qualifies, the shortest route.
    tuned: [vicas_multi, mvp]
    reference: {cas: corrected_closest, setting: {cas.w_c: 0.05}}
    # corrections retrained on the tuned table: the tuned VICASMulti weights chosen at this
    # rate (one table for all rates), 3 networks per encoding, w_c chosen on held-out seeds
    # as the study does (study.wc_selection), flown at every rate
    tuned_table_rate: 40
    tuned_table_cas: [corrected_closest, corrected_sector]
    # the comparison rows (VICASMulti and MVP at their default and tuned settings, the
    # reference setting with every network) flown again per rate in the CASIM mode, on the
    # reported seeds: study.mode_overrides.casim's simulator behaviours, each setting's own
    # knobs (its cas.w_c included)
    casim_comparison: true
  train_seeds: 3
  wc_selection:
    values: [0.02, 0.05, 0.1]
    seeds: [100, 101]
    rates: [20, 60]
  jobs: 2
