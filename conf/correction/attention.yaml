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
# 8, for the training cost (below): at rate 60 (about 300 airborne in the 100 km^2 square,
# 1 km sensing range) an ownship senses about 9 on average; the farther ones are dropped
max_intruders: 8
dqn:
  # mlp (the paper's CorrectionNet over the flat input) | attention (AttentionCorrectionNet)
  network: attention
  # per-intruder embedding width, and the attention heads that pool it (heads divide embed).
  # 16 and 2 with 8 intruders: 75 updates/s of batch 1,024 on one torch thread against 21 at
  # 32, 4 and 16 intruders (and 241 for the paper's MLP): about 14 min of updates per 2M-step
  # network instead of 50 (benchmarks/training/bench_attention.py, docs/reproduce/training.md)
  embed: 16
  heads: 2
  # the MLP after the pooling (pooled embedding + destination features + fraction filled)
  hidden: [64, 32]
