# Pairwise collision-avoidance MDP (SPEC section 1), default "mid3" grid:
# 65 x 24 x 24 x 3 x 3 = 336,960 states.
name: mid3
grid:
  # range to intruder, metres; points evenly from min to max inclusive
  rho: {min: 0.0, max: 1800.0, n: 65}
  # bearing of the intruder relative to ownship heading, and intruder heading relative to
  # ownship heading: n points evenly over [0, 2pi), periodic. The authors' grid
  # (VICAS/src/discretizations/mid3_disc.jl: linspace(0, 2pi, 25), 0 and 2pi the same
  # angle): 24 periodic nodes of 15 deg, so pi and pi/2 are nodes
  theta: {n: 24}
  psi: {n: 24}
  # speeds, m/s
  v_own: {min: 40.0, max: 60.0, n: 3}
  v_int: {min: 40.0, max: 60.0, n: 3}
# time step, s
dt: 1.0
# advisory turn rates, deg/s, in the order SR, WR, MAINTAIN, WL, SL (COC is the sixth action)
turn_rates_deg_s: [-10.0, -5.0, 0.0, 5.0, 10.0]
# sigma-point noise: a nominal point and a +/- pair on each quantity
noise:
  turn_deg_s: 5.0       # added to an advisory's turn rate
  coc_turn_deg_s: 3.0   # COC's turn rate at the perturbed points (0 at the nominal one)
  psi_deg: 7.0
  theta_deg: 3.0
  v_own: 5.0            # m/s
  v_int: 5.0            # m/s
  w_nominal: 0.5
  w_other: 0.05
reward:
  w_conflict: 50.0
  w_a: 3.0              # per (deg/s)^2
  w_nmac: 7000.0
  w_rho: 500.0
  rho_nmac: 150.0       # m
solver:
  discount: 0.95
  tolerance: 1.0e-7     # stop when max |Q_new - Q| falls below
  max_sweeps: 3000
  # states per chunk when building the sparse transition (memory vs. speed)
  chunk_states: 16384
  # threads for the sparse sweep (row blocks multiplied in parallel)
  threads: 2
