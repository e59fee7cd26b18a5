# Numbers shared by every simulator (SPEC sections 4-6); each sim option includes this file.
# Simulation step, s: the pairwise model's step, so the table's advisories mean what they say.
dt: ${mdp.dt}
# Cruise speed of every aircraft, m/s.
speed: 50.0
# An intruder is sensed (gets a pairwise state and a Q row) within this range, m.
sensing_range: 1000.0
# Near mid-air collision: two aircraft closer than this, m.
nmac_radius: 150.0
# COC steering: turn towards the destination at this rate until the heading error is
# below snap_deg, then point straight at it.
steering:
  max_turn_deg_s: 10.0
  snap_deg: 10.0
# tqdm progress bar on long runs (shown only when stderr is a terminal).
progress: true
# numba threads of the compiled airspace step, which shares the ownships among them. null:
# every core numba has (NUMBA_NUM_THREADS) for a single run or the basic launcher's cells,
# one for a multirun's job under any other launcher (joblib, Ray, submitit, SLURM: jobs run
# side by side). The results are the same whatever the count.
threads: null
