"""Guards of the airspace run's tallies (alerts issued, flown and dropped by the shared
sensor), its summary columns, its config checks and its stage timer."""

from __future__ import annotations

import time

import numpy as np
import pytest

from dac.cas.base import NoCAS
from dac.core.config import ConfigError, compose
from dac.sim.airspace import Airspace, StageTimer, Traffic, validate


class AlwaysTurn:
    """A stub CAS: every aircraft gets advisory 0 (a non-COC turn) at every step."""

    name = "always_turn"

    def advise(self, obs):
        return np.zeros(obs.n, dtype=np.int64)


# Two flights at t = 0, 500 m apart (they sense each other); a third takes off at t = 2,
# 5 km from both (it senses nobody). Destinations are far enough that nobody arrives in
# the 4 steps (at most 200 m flown each).
TRAFFIC = Traffic(takeoff_step=np.array([0, 0, 2]),
                  origin=np.array([[1000.0, 1000.0], [1500.0, 1000.0], [1000.0, 6000.0]]),
                  dest=np.array([[9000.0, 1000.0], [9000.0, 9000.0], [9000.0, 6000.0]]),
                  heading=np.array([0.0, 0.0, 0.0]))


def _run(shared_sensor: bool):
    cfg = compose(["cas=nocas", "backend=numpy", "sim.duration_s=4", "sim.progress=false",
                   f"sim.casim.shared_sensor={str(shared_sensor).lower()}"])
    sim = Airspace(cfg, AlwaysTurn(), traffic=TRAFFIC)
    infos = [sim.step() for _ in range(4)]
    return sim, infos


def test_alert_tallies_without_the_shared_sensor():
    """Airborne 2, 2, 3, 3 and every aircraft alerted every step (counted by hand): each
    step reports its alerts, none dropped; alert_frac = 10 / 10, nothing dropped, mean
    airborne 10 aircraft-steps / 4 s."""
    sim, infos = _run(False)
    assert [i.airborne for i in infos] == [2, 2, 3, 3]
    assert [i.alerts for i in infos] == [2, 2, 3, 3]
    assert [i.dropped for i in infos] == [0, 0, 0, 0]
    row = sim.summary()
    assert row["alert_frac"] == 1.0
    assert row["alerts_dropped_frac"] == 0.0
    assert row["mean_airborne"] == pytest.approx(2.5, rel=1e-12)


def test_shared_sensor_drops_every_advisory_when_the_newest_flight_senses_nobody():
    """Shared sensor (CASIM): at t = 0, 1 the newest flight senses the other, so both fly
    their advisories; from t = 2 the newest (the far take-off) senses nobody, so all 3 are
    dropped. Issued 10, flown 4: alert_frac 4 / 10 aircraft-steps, dropped 1 - 4 / 10."""
    sim, infos = _run(True)
    assert [i.alerts for i in infos] == [2, 2, 0, 0]
    assert [i.dropped for i in infos] == [0, 0, 3, 3]
    row = sim.summary()
    assert row["alert_frac"] == pytest.approx(0.4, rel=1e-12)
    assert row["alerts_dropped_frac"] == pytest.approx(0.6, rel=1e-12)


def test_summary_before_any_step_has_nan_rates():
    """A run summarised before its first step (duration 0) reports NaN per-time rates, not
    a ZeroDivisionError."""
    cfg = compose(["cas=nocas", "backend=numpy", "sim.duration_s=4"])
    row = Airspace(cfg, NoCAS(), traffic=TRAFFIC).summary()
    assert row["duration_s"] == 0.0
    assert np.isnan(row["mean_airborne"]) and np.isnan(row["alert_frac"])


def test_bad_initial_heading_names_the_key():
    """The ConfigError names the `sim.initial_heading` key and its two choices."""
    with pytest.raises(ConfigError, match=r"sim\.initial_heading='north'.*'uniform' or "
                                          r"'destination'"):
        validate(compose(["sim.initial_heading=north"]))


def test_missing_backend_key_defaults_to_numba():
    """A config without the top-level `backend` key (`~backend`) runs the numba backend."""
    cfg = compose(["cas=nocas", "~backend"])
    assert "backend" not in cfg
    assert Airspace(cfg, NoCAS(), traffic=TRAFFIC).backend == "numba"


def test_step_charges_the_named_stages():
    """One reference-path step with a StageTimer charges exactly the documented stages
    (the names benchmarks/speed/profile_multi.py reports)."""
    cfg = compose(["cas=nocas", "backend=numpy", "sim.duration_s=4"])
    sim = Airspace(cfg, AlwaysTurn(), traffic=TRAFFIC)
    sim.timer = StageTimer()
    sim.step()
    assert set(sim.timer.seconds) == {"take-off", "pair search", "relative states",
                                      "metrics", "decide", "steering + arrivals"}


def test_stage_timer_counts_from_construction_without_start():
    """A fresh StageTimer's first mark charges the time since it was made (no start())."""
    timer = StageTimer()
    time.sleep(0.01)
    timer.mark("a")
    assert 0.01 <= timer.seconds["a"] < 5.0


def test_takeoff_mean_by_hand():
    """Take-offs per step, worked by hand: 9 flights / km^2 / h over a 2 km square (4 km^2)
    for 100 s steps is 9 * 4 * 100 / 3600 = 1 take-off per step; 1 / km^2 / h over 1 km^2
    for an hour is 1."""
    from dac.sim.airspace import takeoff_mean

    assert takeoff_mean(9.0, 2000.0, 100.0) == pytest.approx(1.0, rel=1e-12)
    assert takeoff_mean(1.0, 1000.0, 3600.0) == pytest.approx(1.0, rel=1e-12)


def test_run_timeseries_carries_the_cell_columns():
    """`run` with `sim.timeseries.every_s` > 0: every time-series row names its cell (cas,
    rate, seed and the casim switches), as the row does, so the series of a sweep can be
    told apart (here a 4 s run, one series row every 2 s)."""
    from dac.sim.airspace import run

    cfg = compose(["cas=nocas", "backend=numpy", "sim.duration_s=4", "sim.n_initial=3",
                   "sim.timeseries.every_s=2", "rate=7.5", "seed=3", "sim.progress=false"])
    df = run(cfg, NoCAS())
    series = df.attrs["timeseries"]
    assert len(series) == 2
    assert (series["rate"] == 7.5).all() and (series["seed"] == 3).all()
    assert (series["cas"] == df["cas"].iloc[0]).all()
    assert df["rate"].iloc[0] == 7.5
    assert not series["casim_shared_sensor"].any()


def test_duration_shorter_than_a_step_names_the_key_and_the_bound():
    """The ConfigError for `sim.duration_s` < `sim.dt` names the key, the value and the
    bound (the step length)."""
    with pytest.raises(ConfigError, match=r"^sim\.duration_s=0\.5: must be >= sim\.dt "
                                          r"\(1\.0\)$"):
        validate(compose(["sim.duration_s=0.5"]))


@pytest.mark.parametrize("key", ["shared_sensor", "unwrapped_heading_error"])
def test_non_boolean_casim_switch_names_the_key_and_the_choices(key):
    """A casim switch given as 1 (not a bool) is a ConfigError naming `sim.casim.<key>`, the
    value and the two choices (the whole message)."""
    with pytest.raises(ConfigError, match=rf"^sim\.casim\.{key}=1: must be true or false$"):
        validate(compose([f"sim.casim.{key}=1"]))


@pytest.mark.parametrize("value", ["0", "99", "two", "true"])
def test_bad_sim_threads_names_the_key_and_the_range(value):
    """`sim.threads` outside 1..NUMBA_NUM_THREADS (or not an integer) is a ConfigError naming
    the key, the value and the range, from `validate` and from `Airspace` itself."""
    import numba

    top = numba.config.NUMBA_NUM_THREADS
    want = rf"^sim\.threads=.*: must be null or an integer from 1 to {top} \(NUMBA_NUM_THREADS\)$"
    cfg = compose([f"sim.threads={value}", "cas=nocas", "sim.duration_s=5"])
    with pytest.raises(ConfigError, match=want):
        validate(cfg)
    with pytest.raises(ConfigError, match=want):
        Airspace(cfg, NoCAS())
