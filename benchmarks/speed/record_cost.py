"""CPU time of one airspace run (VICASMulti, rate 40, 600 s) with the given overrides, three
times in one process (docs/use/visualisation.md: the cost of the recorder and the time series).

    python benchmarks/speed/record_cost.py sim.timeseries.every_s=10
"""
import sys
import time

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace

over = ["cas=vicas_multi", "rate=40", "sim.duration_s=600", "sim.progress=false", *sys.argv[1:]]
cfg = compose(over)
cas = make_cas(cfg)
times = []
for _ in range(3):
    t0 = time.process_time()
    Airspace(cfg, cas).run()
    times.append(time.process_time() - t0)
print(over[4:], "CPU s per run (3 runs):", " ".join(f"{t:.2f}" for t in times))
