# @package _global_
# The verdict (issue 36): every CAS tuned by one symmetric rule over its whole knob space,
# fixed before the run (dac/analysis/budget.py states it): per rate and route budget, each
# CAS's lowest-NMAC setting whose mean route on the held-out seeds is within the budget;
# the mirror for NMAC budgets (the shortest route within each); chosen on tune_seeds, read on
# the reported seeds with paired statistics (networks a random effect, Holm over the table).
#
#   python -m dac.frontier experiment=verdict --plan     # its size and estimated hours
#   python -m dac.frontier experiment=verdict            # resumable; rate by rate
#
# into <paths.multirun>/verdict/{tune,report}; the budget table (verdict_budget.csv/.md) and
# figure (verdict_budget.png) into <paths.figures>/verdict. NOT YET RUN AT FULL SIZE.
study:
  name: verdict
  verdict:
    # the rates in the order they run: 40 and 60 (where the paper makes its claim) first
    rates: [40, 60, 20, 10, 5]
    # the stages run (a sitting can run part: `study.verdict.stages=[train,tune]`, and
    # `dac.publish export` keeps what finished): train (the tune networks first, the others
    # before the first report), tune, report (per rate, after its tune), analysis
    stages: [train, tune, report, analysis]
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]          # reported
    tune_seeds: [100, 101, 102, 103]                # held out: every choice is made on these
    # the corrected CAS's networks (cas.train_seed) per (encoding, table): the report flies
    # all of them, the tuning the first two (fewer networks, the same held-out seeds)
    networks: [0, 1, 2, 3, 4]
    tune_networks: [0, 1]
    # each CAS's whole knob space ({dotted key: values}; floats, as in conf/mdp: an int would
    # key a second copy of the same table). Tables: w_conflict at the paper's w_rho 500.
    grids:
      vicas_multi: {mdp.reward.w_conflict: [15.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1500.0]}
      vicas_closest: {mdp.reward.w_conflict: [15.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1500.0]}
      vicas_sum: {mdp.reward.w_conflict: [15.0, 25.0, 50.0, 100.0, 250.0, 500.0, 1500.0]}
      # the corrected CAS: the table its networks are trained on and fly x w_c (0: Q_lo alone)
      corrected_closest:
        mdp.reward.w_conflict: [50.0, 100.0, 250.0, 500.0]
        cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
      corrected_sector:
        mdp.reward.w_conflict: [50.0, 100.0, 250.0, 500.0]
        cas.w_c: [0.0, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5]
      mvp: {cas.lookahead_s: [10.0, 20.0, 40.0, 60.0], cas.pz_margin: [1.0, 1.2, 1.5]}
    # the budgets, fixed before the run. Route: normalized route length, the same at every
    # rate. NMAC (per flight hour x 1e-3): per rate, spanning the NMAC rates the frontier
    # run's tuned settings reached there (docs/frontier.md), x 2 and x 4 above.
    route_budgets: [1.1, 1.2, 1.3, 1.5, 1.8]
    nmac_budgets:
      40: [3.0, 6.0, 12.0]
      60: [6.0, 12.0, 24.0]
      20: [1.5, 3.0, 6.0]
      10: [0.75, 1.5, 3.0]
      5: [0.5, 1.0, 2.0]
    # the CAS of `grids` flown (null: every one; a preset flying some, experiment=ablation,
    # lists them)
    fly: null
    # the paper's own settings, flown on the reported seeds beside the budget table
    paper_settings:
      vicas_multi: {mdp.reward.w_conflict: 50.0}
      corrected_closest: {mdp.reward.w_conflict: 50.0, cas.w_c: 0.05}
      corrected_sector: {mdp.reward.w_conflict: 50.0, cas.w_c: 0.05}
      mvp: {cas.lookahead_s: 10.0, cas.pz_margin: 1.2}
    # for --plan's hours: wall seconds per airspace run with 2 jobs on this machine's 2 cores
    # (the frontier rerun's grids, docs/frontier.md: 147 runs per rate; rate 20 interpolated,
    # 60 from the first run), per network trained (6 networks in 1,142 s on 2 jobs), and
    # per command started (Hydra, imports, compiled code loaded)
    estimate:
      run_s: {40: 5.1, 60: 12.7, 20: 3.5, 10: 2.0, 5: 2.0}
      network_s: 190.0
      command_s: 15.0
  jobs: 2
