# VICASSum: max over actions of the sum over sensed intruders of the pairwise Q (max-sum).
name: vicas_sum
_target_: dac.cas.base.table_cas
fusion: sum
# storage of the Q table for its lookups: float64 (the solved values) | float32 (half the
# bytes; weights and sums stay float64; see README "Compiled kernels")
q_dtype: float64
