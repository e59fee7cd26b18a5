# `python -m dac.replay`: the animation of airspace runs (dac.replay). Not part of a run's
# config: set these as replay.<key>=<value> on the command line beside the run's overrides.
# time window, s of the run (the run is simulated from 0; end_s <= sim.duration_s)
start_s: 0.0
end_s: 300.0
# render every k-th step of the window (1: every step); NMAC pair-steps of the skipped
# steps still flash in the next frame
every_steps: 1
# frames per second of the written animation
fps: 20
# trail length behind each aircraft, s
trail_s: 20.0
# length of an aircraft's arrow, m
arrow_m: 250.0
# circles on demand: the sensing range and the NMAC radius around every aircraft
sensing_circles: false
nmac_circles: false
# CAS flown side by side, one panel each, on the same traffic (common random numbers);
# empty: the run's own cas
cas: []
# panel size, inches, and resolution
panel_in: 5.0
dpi: 100
# output file (.mp4 or .gif); empty: <paths.outputs>/replay/<cas>_rate<rate>_seed<seed>_<start>-<end>s
# with .mp4, or .gif where imageio-ffmpeg is missing
out: ""
# also write the window's last frame as a PNG here (empty: none)
still: ""
# arrow colours by advisory (SR, WR, MAINTAIN, WL, SL, COC), and the NMAC flash
colors: ["#d62728", "#ff7f0e", "#9467bd", "#17becf", "#1f4fd1", "#9a9a9a"]
nmac_color: "#e8000b"
