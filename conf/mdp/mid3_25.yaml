# The earlier mid3 grid, kept for the grid comparison of the VICASMulti rate-60 experiment
# (README, "Why the paper's low-density numbers differ"): 25 periodic angle nodes of
# 14.4 deg, so pi is not a node. 65 x 25 x 25 x 3 x 3 = 365,625 states.
defaults:
  - mid3
  - _self_
name: mid3_25
grid:
  theta: {n: 25}
  psi: {n: 25}
