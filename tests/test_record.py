"""Locked pairs and the per-run time series (dac.sim.record), on scripted encounters worked
out by hand, and the mutual-nearest rule against brute force."""

import numpy as np
import pandas as pd
import pytest

from dac.analysis import results
from dac.analysis import summary as analysis
from dac.core.config import compose
from dac.run import run_cell
from dac.sim.airspace import Airspace, Traffic
from dac.sim.record import SERIES_COLUMNS, mutual_nearest, nearest_intruder
from dac.sim.traffic import observe, sense_pairs
from dac.table.mdp import ACTION_NAMES

MAINTAIN = ACTION_NAMES.index("MAINTAIN")


class Maintain:
    """Every aircraft flies straight (MAINTAIN) at every step: an advisory, never COC."""

    name = "maintain"

    def advise(self, obs):
        return np.full(obs.n, MAINTAIN)


def scripted(origin, dest, heading, over=()):
    cfg = compose(["cas=nocas", "sim=airspace", "sim.n_initial=0", *over])
    traffic = Traffic(np.zeros(len(origin), dtype=np.int64), np.asarray(origin, float),
                      np.asarray(dest, float), np.asarray(heading, float))
    return Airspace(cfg, Maintain(), traffic)


# Parallel: A and B fly east side by side 400 m apart, their destinations 4 km behind them
# (west). Each is the other's only (so nearest) intruder at every step, both fly an
# advisory, and both get 50 m farther from their destinations every step (speed 50 m/s,
# dt 1 s): one pair locked from step 0 to the end. Route excess per aircraft-step:
# 50 m flown - (-50 m progress) = 100 m; all of the run's excess is the pair's.
PARALLEL = dict(origin=[[5000, 5000], [5000, 5400]], dest=[[1000, 5000], [1000, 5400]],
                heading=[0.0, 0.0])


def test_parallel_pair_flying_away_is_one_lock_lasting_the_whole_run():
    sim = scripted(**PARALLEL, over=["sim.duration_s=100", "sim.timeseries.every_s=10"]).run()
    s = sim.summary()
    assert s["locked_pairs"] == 1
    assert s["locked_mean_s"] == pytest.approx(100.0)
    assert s["locked_excess_frac"] == pytest.approx(1.0)
    assert sim.recorder.total_excess == pytest.approx(2 * 100 * 100.0)
    ts = sim.recorder.series()
    assert list(ts.columns) == list(SERIES_COLUMNS)
    np.testing.assert_allclose(ts["time_s"], np.arange(10, 101, 10))
    # locked once its run is longer than 60 s: at the samples after 70 steps
    assert ts["locked_pairs"].tolist() == [0] * 6 + [1] * 4
    assert (ts["airborne"] == 2).all() and (ts["takeoffs"] == 2).all()
    assert (ts["arrivals"] == 0).all() and (ts["alerting"] == 2).all()
    assert (ts["nmac_pair_steps"] == 0).all()
    # distance at the start of the sampled step (time_s - 1): 4000 + 50 (time_s - 1) m
    np.testing.assert_allclose(ts["mean_dest_dist_m"], 4000 + 50 * (ts["time_s"] - 1))


def test_parallel_pair_shorter_than_the_lock_time_is_not_locked():
    s = scripted(**PARALLEL, over=["sim.duration_s=60"]).run().summary()
    assert s["locked_pairs"] == 0 and np.isnan(s["locked_mean_s"])
    assert s["locked_excess_frac"] == 0.0


def test_parallel_pair_flying_home_is_not_locked():
    # the same pair with destinations ahead: alerting side by side, but closing on them
    s = scripted(PARALLEL["origin"], [[9000, 5000], [9000, 5400]], [0.0, 0.0],
                 over=["sim.duration_s=70"]).run().summary()
    assert s["locked_pairs"] == 0


# Crossing: A flies east from (4000, 5000), B north from (5000, 3800), destinations behind
# both. At t s, A = (4000 + 50t, 5000), B = (5000, 3800 + 50t); with u = 50t their distance
# squared is (u - 1000)^2 + (1200 - u)^2 <= 1000^2 for u in [400, 1800], i.e. t in [8, 36]:
# sensed for 29 steps at most (27 if the float boundaries fall outside), so the candidate
# run lasts under 60 s (not locked), but over a 20 s lock time it is one lock of ~28 s.
CROSSING = dict(origin=[[4000, 5000], [5000, 3800]], dest=[[0, 5000], [5000, 0]],
                heading=[0.0, np.pi / 2])


def test_crossing_pair_is_not_locked():
    s = scripted(**CROSSING, over=["sim.duration_s=80"]).run().summary()
    assert s["locked_pairs"] == 0


def test_crossing_pair_over_a_shorter_lock_time_lasts_its_sensed_window():
    s = scripted(**CROSSING, over=["sim.duration_s=80", "sim.locks.min_s=20"]).run().summary()
    assert s["locked_pairs"] == 1
    assert 27.0 <= s["locked_mean_s"] <= 29.0
    # excess of the locked steps: 2 aircraft x ~28 steps x 100 m, of 2 x 80 x 100 m in all
    assert s["locked_excess_frac"] == pytest.approx(s["locked_mean_s"] / 80.0)


def test_mutual_nearest_matches_brute_force():
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 4000, size=(300, 2))
    heading = rng.uniform(0, 2 * np.pi, 300)
    obs = observe(xy, heading, np.full(300, 50.0), xy + 1.0, sense_pairs(xy, 1000.0))
    i, j = mutual_nearest(nearest_intruder(obs))
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    d[d > 1000.0] = np.inf
    near = np.where(np.isfinite(d.min(1)), d.argmin(1), -1)
    want = {(a, int(near[a])) for a in range(300)
            if near[a] > a and near[near[a]] == a}
    assert set(zip(i.tolist(), j.tolist(), strict=True)) == want
    assert len(want) > 20


def test_run_cell_writes_the_series_beside_the_row_and_loaders_keep_them_apart(tmp_path):
    cfg = compose(["cas=nocas", "sim=airspace", "rate=20", "sim.duration_s=120",
                   "sim.n_initial=30", "sim.timeseries.every_s=30", "sim.progress=false"])
    over = ["cas=nocas", "rate=20", "sim.timeseries.every_s=30"]
    out = run_cell(cfg, tmp_path, {"cas": "nocas", "sim": "airspace"}, over)
    assert not out["skipped"]
    row = pd.read_parquet(tmp_path / "airspace.parquet")
    ts = pd.read_parquet(tmp_path / f"airspace{results.SERIES_SUFFIX}")
    assert ts["time_s"].tolist() == [30.0, 60.0, 90.0, 120.0]
    assert (ts["result_key"] == row["result_key"].iloc[0]).all()
    # the last sample's cumulative counts are the row's
    assert ts["takeoffs"].iloc[-1] == row["flights_created"].iloc[0]
    assert ts["arrivals"].iloc[-1] == row["flights_arrived"].iloc[0]
    assert ts["nmac_pair_steps"].iloc[-1] == row["nmac_pair_steps"].iloc[0]
    assert len(results.load_results(tmp_path)) == 1
    loaded = analysis.load_timeseries(tmp_path)
    assert len(loaded) == 4 and set(loaded["label"]) == {"No CAS"}
    # a complete row whose series went missing is run again, by the job and by the launching
    # process's check (the skip_done sweeper) alike
    keys = results.result_keys(cfg)
    assert results.cell_state(cfg, tmp_path / "airspace.parquet", keys) == "complete"
    (tmp_path / f"airspace{results.SERIES_SUFFIX}").unlink()
    assert results.cell_state(cfg, tmp_path / "airspace.parquet", keys).startswith(
        "complete, but")
    assert not run_cell(cfg, tmp_path, {"cas": "nocas", "sim": "airspace"}, over)["skipped"]
    assert run_cell(cfg, tmp_path, {"cas": "nocas", "sim": "airspace"}, over)["skipped"]


def test_bad_series_and_lock_settings_name_the_key():
    from dac.cli.checks import validate
    from dac.core.config import ConfigError

    with pytest.raises(ConfigError, match="sim.timeseries.every_s"):
        validate(compose(["sim=airspace", "cas=nocas", "sim.timeseries.every_s=0.5"]))
    with pytest.raises(ConfigError, match="sim.locks.min_s"):
        validate(compose(["sim=airspace", "cas=nocas", "sim.locks.min_s=-1"]))


def test_lock_tracker_counts_runs_longer_than_the_lock_time_by_hand():
    from dac.sim.record import LockTracker

    tr = LockTracker(min_steps=3)
    a, b = np.array([7], dtype=np.int64), np.array([9], dtype=np.int64)
    none = np.empty(0, dtype=np.int64)
    # pair 7: 3 steps then gone (not longer than 3: no lock); pair 9: 4 steps (a lock),
    # then 5 more steps still running at the end (a second lock)
    feed = [(a, b), (a, b), (a, b), (none, b), (none, none)] + [(none, b)] * 5
    for x, y in feed:
        keys = np.concatenate([x, y])
        tr.update(keys, np.full(keys.size, 10.0))
    steps, excess = tr.episodes()
    assert sorted(steps.tolist()) == [4, 5]
    assert sorted(excess.tolist()) == [40.0, 50.0]
    assert tr.locked_now() == 1


def test_lock_runs_bridge_gaps_up_to_gap_steps_by_hand():
    from dac.sim.record import LockTracker

    key, none = np.array([3], dtype=np.int64), np.empty(0, dtype=np.int64)
    # present at steps 0-2 and 5-6, absent at 3-4 (a 2-step gap), then gone for good
    present = [1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 0]
    for gap, want in ((2, [7]), (1, [2, 3])):
        tr = LockTracker(min_steps=1, gap_steps=gap)
        for t, p in enumerate(present):
            k = key if p else none
            tr.update(k, np.full(k.size, 1.0), t)
        steps, excess = tr.episodes()
        assert sorted(steps.tolist()) == want
        # excess only from the steps present: 5 in all
        assert excess.sum() == 5.0
