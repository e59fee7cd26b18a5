# VICASClosest: the pairwise Q row of the nearest sensed intruder alone (SPEC 2).
name: vicas_closest
_target_: dac.cas.base.table_cas
fusion: closest
# storage of the Q table for its lookups: float64 (the solved values) | float32 (half the
# bytes; weights and sums stay float64; see README "Compiled kernels")
q_dtype: float64
