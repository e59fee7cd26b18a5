# The authors' fine grid (VICAS/src/discretizations/fine_disc.jl): same model and noise as
# mid3 otherwise. Their axes: rho linspace(0, 2000, 100); theta and phi linspace(0, 2pi, 20),
# whose two ends are the same angle, i.e. 19 periodic intervals of 2pi/19 (n below counts the
# intervals); both speeds linspace(20, 50, 5). 100 * 19 * 19 * 5 * 5 = 902,500 states.
# (fine_disc.jl's own sigma points - 7 points, turn +/-30 deg/s, speeds +/-10 m/s, no angle
# noise, weights 1/3 and 1/9 - are not adopted: the model's 11-point set with mid3's noise is
# kept, so that fine differs from mid3 by its grid alone.)
defaults:
  - mid3
  - _self_
name: fine
grid:
  rho: {min: 0.0, max: 2000.0, n: 100}
  theta: {n: 19}
  psi: {n: 19}
  v_own: {min: 20.0, max: 50.0, n: 5}
  v_int: {min: 20.0, max: 50.0, n: 5}
