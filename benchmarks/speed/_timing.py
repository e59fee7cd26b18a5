"""Timing helpers shared by the benchmark scripts (run as `python benchmarks/<script>.py`)."""

from __future__ import annotations

import time

from dac.sim.airspace import Airspace


def timed(cfg, cas):
    """(finished Airspace, wall s, CPU s of this process) of one airspace run of `cas`."""
    t0, c0 = time.perf_counter(), time.process_time()
    sim = Airspace(cfg, cas).run()
    return sim, time.perf_counter() - t0, time.process_time() - c0
