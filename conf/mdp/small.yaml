# Coarse grid for tests and smoke runs: same model, a solve in a few seconds.
defaults:
  - mid3
  - _self_
name: small
grid:
  rho: {min: 0.0, max: 1800.0, n: 17}
  theta: {n: 13}
  psi: {n: 13}
  v_own: {min: 50.0, max: 50.0, n: 1}
  v_int: {min: 50.0, max: 50.0, n: 1}
solver:
  tolerance: 1.0e-6
