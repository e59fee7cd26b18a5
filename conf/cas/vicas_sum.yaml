# VICASSum: max over actions of the sum over sensed intruders of the pairwise Q (max-sum).
name: vicas_sum
fusion: sum
