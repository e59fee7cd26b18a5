"""The stage-timing hook of `Airspace.step` (benchmarks/speed/profile_multi.py uses it)."""

from __future__ import annotations

import time

from dac.cas.base import NoCAS
from dac.core.config import compose
from dac.sim.airspace import Airspace, StageTimer

STAGES = {"take-off", "pair search", "relative states", "metrics", "decide",
          "steering + arrivals"}


def _run(timer=None):
    cfg = compose(["cas=nocas", "rate=60", "sim.duration_s=30", "seed=3"])
    sim = Airspace(cfg, NoCAS())
    sim.timer = timer
    t0 = time.perf_counter()
    sim.run()
    return sim.summary(), time.perf_counter() - t0


def test_stage_timer_covers_every_stage_and_changes_nothing():
    off, _ = _run()
    timer = StageTimer()
    on, wall = _run(timer)
    # timing changes no number (NaN, e.g. locked_mean_s with no lock, equals NaN here)
    assert on.keys() == off.keys()
    for key in on:
        assert on[key] == off[key] or (on[key] != on[key] and off[key] != off[key]), key
    assert set(timer.seconds) == STAGES
    assert all(s >= 0 for s in timer.seconds.values())
    assert sum(timer.seconds.values()) <= wall


def test_stage_timer_charges_time_since_the_last_mark():
    timer = StageTimer()
    timer.start()
    time.sleep(0.02)
    timer.mark("a")
    timer.mark("b")
    timer.mark("a")
    assert timer.seconds["a"] >= 0.02 and timer.seconds["b"] < 0.02
