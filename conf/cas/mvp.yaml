# MVP: state-based conflict detection (closest point of approach over the look-ahead) and
# Modified Voltage Potential resolution, the geometric baseline of BlueSky (dac/cas/mvp.py).
name: mvp
_target_: dac.cas.mvp.mvp_cas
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
# when conflict free: past_cpa (BlueSky's rule) keeps the heading while a pair it was in
# conflict with is converging, in a loss of separation or bouncing; route_clear resumes only
# when the direct heading to the destination is conflict free; no_conflict resumes at once
resume: past_cpa
# past_cpa: a pair "bounces" when the headings differ by less than this and it is closer than
# the enlarged zone (BlueSky's 30 deg), deg
bounce_deg: 30.0
# past_cpa: a remembered pair is the same encounter only if both aircraft moved at most this
# many steps' flight since it was last seen (else a new encounter: forgotten)
continuity: 1.5
# version of MVP's compiled airspace step (dac/cas/kernels_mvp.py, what backend=numba flies):
# part of the result key, so results made before it (by the numpy path, whose continuous
# runs drift from the kernel's by rounding amplified in dense traffic) are not taken as done
step_version: 1
