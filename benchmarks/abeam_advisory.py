"""The solved mid3 table's advisory for a same-heading intruder abeam (docs/visualisation.md)."""
import numpy as np

from dac.mdp import ACTION_NAMES
from dac.vi import load_table

t = load_table([], progress=False)
print("| rho (m) | intruder at | psi | advisory | Q(best) - Q(COC) | Q(MAINTAIN) - Q(COC) |")
print("|---|---|---|---|---|---|")
for rho in (300, 400, 500, 700):
    for side, th in (("left (theta 90)", 90.0), ("right (theta 270)", 270.0)):
        s = np.array([[rho, np.deg2rad(th), 0.0, 50.0, 50.0]])
        q = t.q_values(s)[0]
        a = int(np.argmax(q))
        print(f"| {rho} | {side} | 0 | {ACTION_NAMES[a]} | {q[a]-q[-1]:.4f} | {q[2]-q[-1]:.4f} |")
