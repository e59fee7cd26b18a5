"""The solved table's advisory for a same-heading intruder abeam (docs/use/visualisation.md).

    python benchmarks/diagnostics/abeam_advisory.py  # the paper's weights (mid3)
    python benchmarks/diagnostics/abeam_advisory.py mdp.reward.w_rho=250 mdp.reward.w_conflict=100

Prints a markdown table: for an intruder 300-700 m to the left (theta 90 deg) or right
(270 deg), same heading (psi 0), both at 50 m/s: the best action, and Q(best) and
Q(MAINTAIN) minus Q(COC). Solves (and caches) the table if it is not in the artifact cache.
"""
import sys

import numpy as np

from dac.table.mdp import ACTION_NAMES
from dac.table.vi import load_table

t = load_table(sys.argv[1:], progress=False)
print("| rho (m) | intruder at | psi | advisory | Q(best) - Q(COC) | Q(MAINTAIN) - Q(COC) |")
print("|---|---|---|---|---|---|")
for rho in (300, 400, 500, 700):
    for side, th in (("left (theta 90)", 90.0), ("right (theta 270)", 270.0)):
        s = np.array([[rho, np.deg2rad(th), 0.0, 50.0, 50.0]])
        q = t.q_values(s)[0]
        a = int(np.argmax(q))
        print(f"| {rho} | {side} | 0 | {ACTION_NAMES[a]} | {q[a] - q[-1]:.4f} | "
              f"{q[2] - q[-1]:.4f} |")
