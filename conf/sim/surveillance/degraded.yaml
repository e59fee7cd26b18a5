# Degraded: a level chosen for this study, not a certified figure. ADS-B position accuracy
# category NACp 7 (95 % of the horizontal error within 0.1 NM = 185.2 m; a 2-D Gaussian holds
# 95 % within 2.45 sigma: sigma = 185.2 / 2.45 = 75.6 m per axis) and velocity category NACv 1
# (95 % within 10 m/s: sigma = 10 / 1.96 = 5.1 m/s, which at the cruise speed of 50 m/s is
# about 5.8 deg of heading), reports 2 steps late, 20 % of them lost, a lost report replaced
# by the last one for up to 5 steps. dac.sim.surveillance.
name: degraded
pos_sigma_m: 75.6
heading_sigma_deg: 5.8
speed_sigma_ms: 5.1
latency_steps: 2
dropout_p: 0.2
hold_steps: 5
