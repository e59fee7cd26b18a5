# VICASMulti: max over actions of the min over sensed intruders of the pairwise Q (SPEC 2).
name: vicas_multi
_target_: dac.cas.base.table_cas
fusion: min
# storage of the Q table for its lookups: float64 (the solved values) | float32 (half the
# bytes; weights and sums stay float64; see README "Compiled kernels")
q_dtype: float64
