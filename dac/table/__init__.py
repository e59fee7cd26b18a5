"""The pairwise MDP and its value-iteration table: the state grid (`grid`), the model
(`mdp`), the compiled build and lookups (`kernels`, `kernels_airspace`), the solved table
and its cache (`vi`).
"""
