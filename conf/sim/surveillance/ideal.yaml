# Perfect surveillance (the default, and the paper's): every intruder within
# sim.sensing_range is seen exactly, instantly, every step. dac.sim.surveillance.
name: ideal
pos_sigma_m: 0.0        # position error per axis, m (std of a Gaussian)
heading_sigma_deg: 0.0  # heading error, deg
speed_sigma_ms: 0.0     # speed error, m/s
latency_steps: 0        # a report is this many steps old
dropout_p: 0.0          # probability that a report is missing
hold_steps: 0           # a missing report is replaced by the last one up to this age, steps
