# The paper's training environment (dac.correction.env.TrafficBatch): one learning ownship,
# 1-8 scripted intruders on a ring. `correction/env=airspace` (or correction.env=airspace)
# trains in the airspace simulator instead (conf/correction/env/airspace.yaml).
# which environment: ring | airspace (left out of the network key at ring, so the
# networks trained before this option keep their keys)
kind: ring
# environments stepped together in one numpy pass (one Q-table lookup for all their pairs);
# 32 halves the per-step Python overhead of 16 (benchmarks/training/bench_train.py)
n_envs: 32
# the step, advisory turn rates and COC steering are the simulator's (sim.dt,
# mdp.turn_rates_deg_s, sim.steering: dac.sim.traffic.Kinematics)
own_speed: ${sim.speed}  # m/s
dest_range: 10000.0      # m, destination distance from the start, random direction
arrival_radius: 120.0    # m, episode ends (terminated) on arrival
max_steps: 1000          # episode truncated after this many steps
# intruders appear on a ring around the ownship and fly to another point of it
ring_radius: 1200.0      # m; an intruder leaves once beyond it (or at its goal)
intruder_speed: {min: '${sim.speed}', max: '${sim.speed}'}   # m/s, uniform
goal_offset_deg: {min: 45.0, max: 315.0}  # goal angle = spawn angle + U(min, max)
heading_noise_deg: 20.0  # initial heading = bearing to goal + N(0, this)
intruder_arrival_radius: 120.0
# live intruders kept at once: a target count drawn per episode, uniform in [min, max];
# intruders that leave are replaced
n_intruders: {min: 1, max: 8}
# intruders fly VICAS against their most threatening neighbour (lowest max-Q among the
# ownship and the other intruders within sensing range): softmax | greedy
intruder_policy: softmax
# softmax temperature in normalised-Q units (Q rows of the table differ by ~0.005-0.05;
# a temperature of 1 would make intruders' advisories almost uniformly random)
softmax_temperature: 0.001
# encounter bearing distribution (relative to ownship heading): 30 bins of 12 deg centred
# at 6, 18, ..., 354 deg; the first 15 probabilities, the other 15 mirror them
bearing_bin_deg: 12.0
bearing_probs_half: [0.0489, 0.0474, 0.0474, 0.0459, 0.0425, 0.0403, 0.0365, 0.0333, 0.0304,
                     0.0269, 0.0237, 0.0210, 0.0194, 0.0183, 0.0181]
