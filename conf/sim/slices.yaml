# Policy slice (SPEC 6): a four-aircraft encounter with fixed headings; the ownship and two
# intruders fixed, the ownship's advisory over a grid of positions of the free intruder.
# Positions in m, headings in deg counter-clockwise from east; the ownship is at the origin.
defaults:
  - _base
  - _self_
name: slices
ownship: {x: 0.0, y: 0.0, heading_deg: 90.0}
intruders:
  - {x: 600.0, y: 400.0, heading_deg: 180.0}
  - {x: -500.0, y: 600.0, heading_deg: 0.0}
free_intruder_heading_deg: 270.0
# grid of the free intruder's position: [-extent, extent]^2 with `cells` points per axis
extent: 1000.0
cells: 81
# the ownship's destination lies dest_distance ahead of it, m
dest_distance: 5000.0
