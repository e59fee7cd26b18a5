# Trajectory samples (SPEC 6): a scripted encounter flown by every aircraft with the CAS.
# Three aircraft at 0, 125 and 240 deg on circles of 2000, 1950 and 2050 m, each heading
# through the centre for the opposite side: under No CAS they meet near the centre within
# about a second of each other (an NMAC). Not mirror-symmetric, so that no two aircraft are
# forced into mirrored choices. Positions m, headings deg counter-clockwise from east.
defaults:
  - _base
  - _self_
name: trajectories
aircraft:
  - {x: 2000.0, y: 0.0, heading_deg: 180.0, dest_x: -2000.0, dest_y: 0.0}
  - {x: -1118.5, y: 1597.3, heading_deg: -55.0, dest_x: 1118.5, dest_y: -1597.3}
  - {x: -1025.0, y: -1775.4, heading_deg: 60.0, dest_x: 1025.0, dest_y: 1775.4}
arrival_radius: 80.0
max_steps: 300
