# Deep correction over ALL sensed intruders (beyond the paper: issue 37): the `max_intruders`
# nearest, nearest first, for a permutation-invariant network (attention pooling over the
# slots, dac.correction.network.AttentionCorrectionNet). Everything else (environment,
# reward, DQN) is closest.yaml's, hence sector.yaml's.
defaults:
  - closest
  - _self_
name: attention
encoding: attention
# intruders encoded per ownship: the nearest this many within sensing range (farther ones
# dropped); the input is max_intruders x 5 scaled slots, max_intruders presence flags (1/0),
# then the 3 destination features (dac.cas.encoding.Encoder.obs_dim = 6 max_intruders + 3)
max_intruders: 16
dqn:
  # mlp (the paper's CorrectionNet over the flat input) | attention (AttentionCorrectionNet)
  network: attention
  # per-intruder embedding width, and the attention heads that pool it (heads divide embed)
  embed: 32
  heads: 4
  # the MLP after the pooling (pooled embedding + destination features + fraction filled)
  hidden: [64, 32]
