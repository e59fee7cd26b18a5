# Airspace experiment (SPEC 4): take-offs at `rate` (top-level key, flights / km^2 / h)
# into a square, every aircraft flying the same CAS.
defaults:
  - _base
  # what each aircraft sees of the others (conf/sim/surveillance: ideal | adsb | degraded;
  # `sim/surveillance=adsb` on the command line), dac.sim.surveillance
  - surveillance: ideal
  - _self_
name: airspace
# side of the square, m; origins and destinations uniform in it
square_m: 10000.0
duration_s: 5000.0
# aircraft in the air at t = 0 (then a Poisson number of take-offs each step with mean
# rate * square area / 3600 s * dt)
n_initial: 100
# an aircraft within this distance of its destination has arrived and is removed, m
arrival_radius: 150.0
# initial heading: "uniform" (SPEC) or "destination" (pointing at it)
initial_heading: uniform
# The authors' simulator behaviours (CASIM, parachutel/DeepCorrectionCAS), off by default;
# experiment=paper_casim turns them on. Each is a column of the parquet rows (casim_<key>).
casim:
  # one sensor object shared by every aircraft (Airspace_Control_module.jl create_ac):
  # every advisory of a step is dropped when the newest airborne flight senses nobody
  # (update_dynamics.jl update_all_dynamics)
  shared_sensor: false
  # COC snaps onto the destination bearing by the unwrapped |bearing - heading|
  # (update_dynamics.jl go_to_dest)
  unwrapped_heading_error: false
  # the corrected CAS's destination inputs (distance and previous distance) divided by:
  # fixed (correction.scale.dest, 10 km, as in training) | route (each flight's nominal route
  # length, so both start at 1.0: get_observation.jl normalize_obs!)
  dest_scale: fixed
# memory guard: a run whose expected airborne count (initial flights plus take-offs per s
# times the mean straight flight time) exceeds this is refused before it starts; the
# paper's densest cell (rate 60) has about 270 airborne
max_airborne: 5000
# Locked pairs (dac.sim.record, docs/use/visualisation.md): two aircraft that are each other's
# nearest sensed intruder, both flying an advisory (non-COC) and both getting farther from
# their destinations, over a run longer than min_s seconds (first to last such step) with
# no gap (steps without it) longer than gap_s seconds. Counted in every airspace row
# (locked_pairs, locked_mean_s, locked_excess_frac).
locks:
  min_s: 60.0
  gap_s: 5.0
# Per-run time series (dac.sim.record.SERIES_COLUMNS) written beside the row as
# airspace_timeseries.parquet: one row at the end of every every_s seconds (a multiple of
# dt); 0 = off. The study turns it on for its airspace sweeps (study.timeseries_every_s).
timeseries:
  every_s: 0
# the share of flights that carry no CAS (they fly their route, are sensed, and count in every
# metric; the row then splits NMAC pair-steps by equipage), dac.sim.surveillance
equipage:
  fraction: 0.0
