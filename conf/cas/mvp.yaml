# MVP: state-based conflict detection (closest point of approach over the look-ahead) and
# Modified Voltage Potential resolution, the geometric baseline of BlueSky (dac/mvp.py).
name: mvp
# continuous: fly the MVP turn rate (limited to the advisories' largest rate);
# quantised: fly the nearest of the five advisories' turn rates
variant: continuous
# protected zone radius = nmac_radius_m * pz_margin, m. 1.2 and 10 s below: of margins
# 1.0, 1.2, 1.5 and look-aheads 10, 20 s (a 500 s airspace at rate 60, seed 0), NMAC rate near
# the lowest (14.3 vs 12.6 /fh at 1.5, 20 s) with a much shorter route (1.47 vs 1.65)
nmac_radius_m: ${sim.nmac_radius}
pz_margin: 1.2
# a conflict: the projected intrusion into the zone starts within this time, s
lookahead_s: 10.0
# resolve to the zone radius times this factor (BlueSky's RFACH default)
resolution_factor: 1.05
# a pair whose predicted miss distance is below this is head-on: resolve perpendicular to
# the line of sight (BlueSky's 10 m), m
headon_dcpa_m: 10.0
# the MVP displacement is spread over |t_cpa|, floored at this (one step), s
tcpa_floor_s: ${sim.dt}
# when conflict free: route_clear resumes to the destination only when its direct heading
# is conflict free (else keeps the heading); no_conflict resumes at once (default: route_clear
# runs away at rate 60, aircraft holding headings out of the square)
resume: no_conflict
