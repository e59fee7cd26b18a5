# Stress test (SPEC 5): N aircraft on an annulus heading for the opposite side, many episodes.
defaults:
  - _base
  # what each aircraft sees of the others (conf/sim/surveillance), dac.sim.surveillance
  - surveillance: ideal
  - _self_
name: stress
# numbers of aircraft; one row per N (sweep `sim.n_aircraft=[2,3]` or a single N)
n_aircraft: [2, 3, 4, 5, 6, 7]
episodes: 2000
# start and destination radii drawn uniformly in [radius_min, radius_max], m
radius_min: 2000.0
radius_max: 4000.0
# starts at one of n_angles evenly spaced angles; the destination is on the opposite side
n_angles: 50
# no two starts closer than this, m (episodes that violate it are redrawn)
min_separation: 150.0
# an aircraft within this distance of its destination has arrived, m
arrival_radius: 80.0
# an episode ends when all arrive, at the first NMAC, or after max_steps steps
max_steps: 300
# episodes simulated together in one batch (memory vs. speed)
batch_episodes: 2000
