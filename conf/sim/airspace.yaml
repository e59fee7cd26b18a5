# Airspace experiment (SPEC 4): take-offs at `rate` (top-level key, flights / km^2 / h)
# into a square, every aircraft flying the same CAS.
defaults:
  - _base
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
# memory guard: a run whose expected airborne count (initial flights plus take-offs per s
# times the mean straight flight time) exceeds this is refused before it starts; the
# paper's densest cell (rate 60) has about 270 airborne
max_airborne: 5000
