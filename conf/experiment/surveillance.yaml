# @package _global_
# Does the ranking survive real surveillance? (dac.sim.surveillance, docs/results/surveillance.md)
# Every CAS of the comparison at rates 20, 40 and 60, under each surveillance level
# (conf/sim/surveillance: ideal, adsb, degraded) x share of unequipped flights (0, 10 %, 30 %),
# 10 traffic seeds, the same traffic for every cell of a seed:
#
#   python -m dac.run -m experiment=surveillance                      # 1,350 airspace cells
#   python -m dac.run -m experiment=surveillance rate=40 seed=0,1,2   # a slice first
#
# The corrected CAS fly network 0 at the w_c given here; VICASMulti and MVP fly their
# configured settings. NOT YET: the tuned settings of the verdict (issue 36's budget rule)
# replace these once that experiment is exported, and the statistics of dac.analysis.stats
# (paired by seed, networks as a random effect) are read off the rows.
sweep_id: surveillance
cas:
  w_c: 0.05
sim:
  name: airspace
hydra:
  sweeper:
    params:
      cas: nocas,vicas_multi,mvp,corrected_closest,corrected_sector
      rate: 40,60,20
      sim/surveillance: ideal,adsb,degraded
      sim.equipage.fraction: 0.0,0.1,0.3
      seed: 0,1,2,3,4,5,6,7,8,9
