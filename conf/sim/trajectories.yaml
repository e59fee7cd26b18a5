# Trajectory samples (SPEC 6): a scripted encounter flown by every aircraft with the CAS.
# Three aircraft 120 deg apart on a circle, each heading for the opposite side, so that
# under No CAS they meet at the centre (an NMAC). Positions m, headings deg from east.
defaults:
  - _base
  - _self_
name: trajectories
aircraft:
  - {x: 2000.0, y: 0.0, heading_deg: 180.0, dest_x: -2000.0, dest_y: 0.0}
  - {x: -1000.0, y: 1732.05, heading_deg: -60.0, dest_x: 1000.0, dest_y: -1732.05}
  - {x: -1000.0, y: -1732.05, heading_deg: 60.0, dest_x: 1000.0, dest_y: 1732.05}
arrival_radius: 80.0
max_steps: 300
