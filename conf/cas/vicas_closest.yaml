# VICASClosest: the pairwise Q row of the nearest sensed intruder alone (SPEC 2).
name: vicas_closest
fusion: closest
