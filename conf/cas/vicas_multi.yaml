# VICASMulti: max over actions of the min over sensed intruders of the pairwise Q (SPEC 2).
name: vicas_multi
fusion: min
