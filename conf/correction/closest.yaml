# Deep correction with the 4 closest intruders, nearest first (paper "Closest Intruders").
defaults:
  - sector
  - _self_
name: closest
encoding: closest
