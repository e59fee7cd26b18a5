# @package _global_
# CorrectedAttention (beyond the paper, issue 37): VICASMulti plus a deep correction whose
# network attends over the 8 nearest sensed intruders (correction=attention). Q_lo
# (cas.q_lo: slots) fuses the 8 encoded intruders: VICASMulti's max-min wherever at most 8
# are sensed. Everything else: _corrected.yaml.
defaults:
  - _corrected
  - override /correction: attention
  - _self_
cas:
  name: corrected_attention
  encoding: attention
  # the compiled forward (numba) is the MLP's; the attention network has torch's only. The
  # compiled airspace step covers the 4-slot encodings: this CAS flies the numpy reference
  # (the simulator's sensed pairs, the numpy encoding, the table's lookups) on any backend
  forward: torch
  # not in `cas=all` nor `study.cas: all` (its network is not yet trained at full size nor
  # compared): name it (`cas=corrected_attention`) to fly it
  in_all: false
