# Alert frequency vs number of intruders (SPEC 6): random encounters with k intruders inside
# the sensing range; how often the ownship's CAS issues a non-COC advisory.
defaults:
  - _base
  - _self_
name: alerts
n_intruders: [1, 2, 3, 4, 5, 6, 7, 8]
samples: 5000
# intruders uniform (by area) in the annulus rho_min..sensing_range around the ownship, with
# uniform headings; the ownship's destination lies dest_distance ahead of it, m
rho_min: 0.0
dest_distance: 5000.0
