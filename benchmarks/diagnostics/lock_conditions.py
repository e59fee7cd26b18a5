"""How often the locked-pair conditions hold, and how long their runs last, in one run
(docs/use/visualisation.md, "Locked pairs").

    python benchmarks/diagnostics/lock_conditions.py vicas_multi 0  # gap_s = 0: unbroken runs only
    python benchmarks/diagnostics/lock_conditions.py vicas_multi 5

Rate 40, seed 0, 600 s, sim.locks.min_s=60. Prints the mutual-nearest pair-steps, those
with both alerting, with both moving away, with all three, and the run's lock summary.
"""
import sys

import numpy as np

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace
from dac.sim.record import Recorder, mutual_nearest
from dac.table.mdp import COC


class Counting(Recorder):
    def __init__(self, sim):
        super().__init__(sim)
        self.counts = np.zeros(4, dtype=np.int64)

    def step(self, sim, obs, advisory, dist_after, arrival_radius):
        super().step(sim, obs, advisory, dist_after, arrival_radius)
        alert, away = advisory != COC, dist_after > obs.dest_dist
        i, j = mutual_nearest(obs)
        both_alert, both_away = alert[i] & alert[j], away[i] & away[j]
        self.counts += [i.size, both_alert.sum(), both_away.sum(), (both_alert & both_away).sum()]


cas, gap = sys.argv[1], sys.argv[2]
cfg = compose([f"cas={cas}", "rate=40", "sim.duration_s=600", "sim.progress=false",
               "sim.locks.min_s=60", f"sim.locks.gap_s={gap}"])
sim = Airspace(cfg, make_cas(cfg), recorder=Counting(cfg.sim)).run()
print(f"{cas} gap_s={gap}: mutual-nearest pair-steps, both alerting, both moving away, all "
      f"three: {sim.recorder.counts.tolist()}; {sim.recorder.summary()}")
