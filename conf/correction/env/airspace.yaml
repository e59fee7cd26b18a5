# Training in the airspace it flies (dac.correction.airspace_env.AirspaceBatch): the airspace
# simulator itself (conf/sim/airspace.yaml: square, speed, sensing, take-offs, arrivals), every
# airborne aircraft flying the corrected policy of the one network being trained (epsilon-
# greedy, parameter sharing), every aircraft-step a transition into the one replay buffer.
# An episode is a window of airspace time at a take-off rate drawn from `rate`, after a
# warm-up flown by the table alone (VICASMulti: argmax Q_lo) so that the density is the
# rate's; each flight's return runs from the window's start (or its take-off) to its
# arrival (terminated) or the window's end (truncated). The reward is the ring's
# (correction.reward, `dac.correction.env.correction_reward`), per aircraft.
defaults:
  # the ring's keys stay (its reward and kinematics settings are shared; the rest unused)
  - ring
  - _self_
kind: airspace
# take-off rate of each episode, flights / km^2 / h: uniform in [min, max]
rate: {min: 20.0, max: 60.0}
# s of airspace time flown by the table alone before the window (about twice the mean
# straight flight time across the 10 km square at 50 m/s)
warmup_s: 200.0
# s of airspace time whose aircraft-steps are transitions
window_s: 400.0
