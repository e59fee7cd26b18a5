# `python -m dac.reproduce` (make reproduce): every experiment the pages cite, as stages, each
# exported into results/<name>/ (dac.publish export) and then the pages regenerated
# (dac.publish pages). Not a Hydra config: read by dac.reproduce alone.
#
# A stage is done when results/<name>/manifest.json is committed and a sample of its rows'
# result keys still match today's code. `estimate_h` is an ESTIMATE of the stage's wall time
# from empty on this project's 2-core reference machine, from the pages' own stage times
# (docs/reproduce/benchmarks.md, docs/results/frontier.md, docs/casim/corrected.md); the
# measured figure of a run replaces it.
#
# Commands run from the project root with the venv's python in place of `python`; every
# `dac.*` command also gets the launcher overrides given to dac.reproduce (e.g.
# hydra/launcher=ray). `{paper.chosen_w_c.<cas>}` is read from results/paper/manifest.json
# (the study's w_c choice), so a later stage flies the weight the study chose.
stages:
  - name: paper
    what: the 10-seed study in both simulator modes (README headline, docs/results/results.md)
    commands:
      - python -m dac.study experiment=paper
    sources: [multirun/paper]
    estimate_h: 1.1
  - name: frontier
    what: every CAS over its knob grid, the tuned baselines, the tuned table (docs/results/frontier.md)
    commands:
      - python -m dac.frontier experiment=frontier
    sources: [multirun/frontier]
    estimate_h: 2.7
  - name: qlo_all
    what: the corrected CAS with Q_lo over every sensed intruder (docs/results/results.md)
    commands:
      - python -m dac.run -m sim=airspace cas=corrected_closest cas.w_c={paper.chosen_w_c.corrected_closest} cas.q_lo=all rate=5,10,20,40,60 seed=0,1,2 cas.train_seed=0 experiment=paper sweep_id=paper_qlo_all
      - python -m dac.run -m sim=airspace cas=corrected_sector cas.w_c={paper.chosen_w_c.corrected_sector} cas.q_lo=all rate=5,10,20,40,60 seed=0,1,2 cas.train_seed=0 experiment=paper sweep_id=paper_qlo_all
    sources: [multirun/paper_qlo_all]
    estimate_h: 0.4
  - name: casim_switches
    what: the corrected CAS in the CASIM mode under each of the authors' switches (docs/casim/corrected.md)
    commands:
      - python -m benchmarks.fidelity.casim_switches run --cas corrected_closest --wc {paper.chosen_w_c.corrected_closest} --sweep casim_switches_closest --train-seeds 0 1 2
      - python -m benchmarks.fidelity.casim_switches run --cas corrected_sector --wc {paper.chosen_w_c.corrected_sector} --sweep casim_switches_sector --train-seeds 0 1 2
    sources: [multirun/casim_switches_closest, multirun/casim_switches_sector]
    estimate_h: 1.3
  - name: reward_weights
    what: the reward-weight grid in both modes (docs/results/reward-weights.md)
    commands:
      - python -m dac.run -m experiment=reward_grid sweep_id=reward_grid
      - python -m dac.run -m experiment=reward_grid sim.casim.shared_sensor=true sim.casim.unwrapped_heading_error=true sweep_id=reward_grid_casim
    sources: [multirun/reward_grid, multirun/reward_grid_casim]
    estimate_h: 0.8
  - name: mvp
    what: MVP's variants in the study's airspace (docs/results/mvp.md)
    commands:
      - python -m dac.run -m sim=airspace cas=mvp cas.variant=continuous,quantised rate=5,10,20,40 seed=0,1,2 sweep_id=mvp_variants
    sources: [multirun/mvp_variants]
    estimate_h: 0.3
  - name: locked_pairs
    what: time series and locked pairs at rates 20-60 (README "See the airspace", docs/use/visualisation.md)
    commands:
      - python -m dac.run -m cas=vicas_multi,mvp,nocas rate=20,40,60 seed=0 sim.timeseries.every_s=10 sweep_id=visible/locks5000
      - python -m dac.run -m cas=corrected_closest cas.w_c={paper.chosen_w_c.corrected_closest} rate=20,40,60 seed=0 sim.timeseries.every_s=10 sweep_id=visible/locks5000
    sources: [multirun/visible/locks5000]
    estimate_h: 1.0
