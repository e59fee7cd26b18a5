# ADS-B-like, from BlueSky's ADS-B model (bluesky/traffic/adsbmodel.py, `setnoise`): Gaussian
# transmission noise of 1e-4 degree on latitude and longitude (1e-4 x 111,320 m/deg = 11.1 m
# per axis; BlueSky adds none to track or speed) and a truncation interval `trunctime` of
# 0 s, i.e. a report every step. dac.sim.surveillance.
name: adsb
pos_sigma_m: 11.1
heading_sigma_deg: 0.0
speed_sigma_ms: 0.0
latency_steps: 0
dropout_p: 0.0
hold_steps: 0
