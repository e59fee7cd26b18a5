"""Guards of the numbers the frontier's verdict rests on (docs/testing.md, issue 34 item 8):
locked pairs need both aircraft alerting, every result key reaches the result key, a
zero-row result file is empty, and the route length is over the arrived flights only.
Each is worked out by hand or checked against an independent listing."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from dac.analysis import results
from dac.core.config import compose, is_non_result
from dac.sim.airspace import Airspace, Traffic
from dac.sim.record import Recorder
from dac.table.mdp import ACTION_NAMES, COC

MAINTAIN = ACTION_NAMES.index("MAINTAIN")

# ------------------------------------------------------------ locked pairs: both alerting --


def scripted_recorder(advisories, steps=10, min_s=3.0):
    """A Recorder fed `steps` steps by hand (dt 1 s, speed 50 m/s): aircraft 0 and 1 are each
    other's nearest, so are 2 and 3 (when there are four); every aircraft ends every step
    50 m farther from its destination (1000 + 50 t before, 1000 + 50 (t + 1) after). So every
    aircraft-step has a route excess of 50 - (-50) = 100 m, and a pair whose two aircraft
    both alert is locked from step 0 to the last: `steps` s, longer than `min_s`."""
    cfg = compose(["sim=airspace", f"sim.locks.min_s={min_s}", "sim.locks.gap_s=0"])
    assert float(cfg.sim.dt) == 1.0 and float(cfg.sim.speed) == 50.0
    rec = Recorder(cfg.sim)
    advisories = np.asarray(advisories, dtype=np.int64)
    n = advisories.size
    nearest = np.arange(n) ^ 1                 # 0 <-> 1, 2 <-> 3
    for t in range(steps):
        sim = SimpleNamespace(ids=np.arange(n, dtype=np.int64), t=t, _next=n,
                              nmac=SimpleNamespace(pair_steps=0))
        before = np.full(n, 1000.0 + 50 * t)
        rec.step(sim, advisories, nearest, before, before + 50.0, 150.0)
    return rec


def test_a_pair_both_alerting_and_flying_away_is_one_lock():
    s = scripted_recorder([MAINTAIN, MAINTAIN]).summary()
    assert s["locked_pairs"] == 1
    assert s["locked_mean_s"] == pytest.approx(10.0)
    assert s["locked_excess_frac"] == pytest.approx(1.0)    # all of the run's excess


@pytest.mark.parametrize("advisories", [[MAINTAIN, COC], [COC, MAINTAIN], [COC, COC]],
                         ids=["first_alerts", "second_alerts", "neither_alerts"])
def test_a_pair_where_one_or_neither_aircraft_alerts_is_never_locked(advisories):
    """Same geometry, mutual nearest, both flying away for 10 s (> 3 s): with one aircraft
    (either) or neither flying an advisory there is no lock."""
    rec = scripted_recorder(advisories)
    s = rec.summary()
    assert s["locked_pairs"] == 0 and np.isnan(s["locked_mean_s"])
    assert s["locked_excess_frac"] == 0.0
    assert rec.total_excess == pytest.approx(2 * 10 * 100.0)   # the excess is still counted


def test_only_the_pair_with_both_alerting_is_locked_beside_a_half_alerting_pair():
    """Pair (0, 1) both alert; in pair (2, 3) only 3 does: one lock, with pair (0, 1)'s
    excess only: 2 aircraft x 10 steps x 100 m of the run's 4 x 10 x 100 m."""
    s = scripted_recorder([MAINTAIN, MAINTAIN, COC, MAINTAIN]).summary()
    assert s["locked_pairs"] == 1
    assert s["locked_mean_s"] == pytest.approx(10.0)
    assert s["locked_excess_frac"] == pytest.approx(0.5)


# ------------------------------------------------------------------------ result keys ----


def _leaves(node, prefix=""):
    for k, v in node.items():
        if isinstance(v, dict) and v:
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _other(value):
    """A value of the same kind that no normalisation can make equal to `value`."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 7
    if isinstance(value, float):
        return 2.0 * value + 0.37
    if isinstance(value, str):
        return value + "_other"
    if isinstance(value, list):
        return [*value, _other(value[-1])] if value else [1]
    if value is None:
        return 0.37
    if isinstance(value, dict):        # an empty mapping
        return {"other": 1}
    raise TypeError(value)


def _set(tree, dotted, value):
    *parents, leaf = dotted.split(".")
    for p in parents:
        tree = tree[p]
    tree[leaf] = value


# a CAS flying both a table and a network: every key outside NON_RESULT_KEYS is read
@pytest.mark.parametrize("over", [["cas=corrected_closest", "sim=airspace", "rate=40"],
                                  ["cas=corrected_sector", "sim=stress"]],
                         ids=["corrected_closest_airspace", "corrected_sector_stress"])
def test_every_result_key_changes_the_result_key_one_at_a_time(over):
    """For each leaf of the resolved config not under dac.core.config.NON_RESULT_KEYS (the
    listing independent of results.result_config), two configs that differ in that leaf
    alone get different result keys; the non-result leaves leave it as it is."""
    base = OmegaConf.to_container(compose(over), resolve=True)
    key = results.result_keys(OmegaConf.create(base))["result_key"]
    same, checked = [], []
    for name, value in _leaves(base):
        other = copy.deepcopy(base)
        _set(other, name, _other(value))
        changed = results.result_keys(OmegaConf.create(other))["result_key"] != key
        if is_non_result(name):
            assert not changed, f"{name} is a non-result key but moved the result key"
        else:
            checked.append(name)
            if not changed:
                same.append(name)
    assert "cas.w_c" in checked and "mdp.reward.w_conflict" in checked
    assert len(checked) > 40, checked
    assert same == [], f"result keys that do not reach the result key: {same}"


def test_w_c_alone_moves_the_result_key_but_not_the_network_key():
    """cas.w_c is the evaluation weight: the same network flown, another result."""
    a = results.result_keys(compose(["cas=corrected_closest", "cas.w_c=0.05"]))
    b = results.result_keys(compose(["cas=corrected_closest", "cas.w_c=0.3"]))
    assert a["network_key"] == b["network_key"] and a["table_key"] == b["table_key"]
    assert a["result_key"] != b["result_key"]


def test_a_zero_row_result_file_with_matching_keys_is_empty(tmp_path):
    """A parquet written with the cell's own keys (and config) but no rows is "empty", not
    complete; the same file with one row is complete."""
    cfg = compose(["cas=nocas", "sim=airspace", "sim.duration_s=20"])
    keys = results.result_keys(cfg)
    columns = list(results.AIRSPACE_COLUMNS)
    empty = pd.DataFrame({c: pd.Series([], dtype=float) for c in columns})
    path = results.write_parquet(empty, tmp_path / "empty" / "airspace.parquet", cfg, keys)
    assert results.read_keys(path) == keys
    assert results.stored_state(path, keys) == "empty"
    assert results.cell_state(cfg, path, keys) == "empty"
    assert not results.is_complete(path, cfg)
    one = pd.DataFrame([{c: 1.0 for c in columns}])
    full = results.write_parquet(one, tmp_path / "full" / "airspace.parquet", cfg, keys)
    assert results.stored_state(full, keys) == "complete" and results.is_complete(full, cfg)


# ------------------------------------------------------- route length: arrived flights ----


class Coc:
    """Every aircraft flies COC (No CAS): straight at its destination."""

    name = "coc"

    def advise(self, obs):
        return np.full(obs.n, COC)


def test_route_length_is_over_the_arrived_flights_with_others_still_airborne():
    """Three flights, each pointing at its destination, 100 s at 50 m/s:
    A (1000, 5000) -> (3000, 5000), 2000 m: after step k it is 2000 - 50 k away, < 150 m
    first at k = 38 (100 m), so it arrives having flown 38 x 50 = 1900 m;
    B (1000, 1000) -> (9000, 1000), 8000 m, and C (taking off at t = 20 s) (5000, 9500) ->
    (5000, 2000), 7500 m, are still in the air at the end. Over the arrived flight only:
    (1900 + 150) / 2000 = 1.025 (over all three it would be 2050 / 17500)."""
    cfg = compose(["cas=nocas", "sim=airspace", "sim.n_initial=0", "sim.duration_s=100"])
    assert float(cfg.sim.arrival_radius) == 150.0 and float(cfg.sim.speed) == 50.0
    origin = np.array([[1000.0, 5000.0], [1000.0, 1000.0], [5000.0, 9500.0]])
    dest = np.array([[3000.0, 5000.0], [9000.0, 1000.0], [5000.0, 2000.0]])
    heading = np.arctan2(*(dest - origin).T[::-1])
    traffic = Traffic(np.array([0, 0, 20]), origin, dest, heading)
    sim = Airspace(cfg, Coc(), traffic).run()
    row = sim.summary()
    assert row["flights_created"] == 3 and row["flights_arrived"] == 1
    assert sim.n == 2 and sorted(sim.ids.tolist()) == [1, 2]
    assert row["route_len_norm"] == pytest.approx((1900.0 + 150.0) / 2000.0, rel=1e-12)


# ------------------------------------------- record: a step other than 1 s, the series ----


def test_lock_duration_is_in_seconds_at_a_half_second_step():
    """dt = 0.5 s: a pair both alerting and flying away (25 m farther each step) for 10
    steps is one lock of 10 x 0.5 = 5 s (min_s 1 s = 2 steps)."""
    cfg = compose(["sim=airspace", "sim.dt=0.5", "mdp.dt=0.5", "sim.locks.min_s=1.0",
                   "sim.locks.gap_s=0"])
    rec = Recorder(cfg.sim)
    for t in range(10):
        sim = SimpleNamespace(ids=np.arange(2), t=t, _next=2, nmac=SimpleNamespace(pair_steps=0))
        before = np.full(2, 1000.0 + 25 * t)
        rec.step(sim, np.full(2, MAINTAIN), np.array([1, 0]), before, before + 25.0, 150.0)
    s = rec.summary()
    assert s["locked_pairs"] == 1 and s["locked_mean_s"] == pytest.approx(5.0)


@pytest.mark.parametrize("dt,every,ok", [(1.0, 1.5, False), (1.0, 0.5, False), (1.0, 2.0, True),
                                         (0.5, 1.0, True), (0.5, 0.75, False)])
def test_series_interval_must_be_a_whole_number_of_steps(dt, every, ok):
    from dac.core.config import ConfigError
    from dac.sim.record import validate

    sim = compose(["sim=airspace", f"sim.timeseries.every_s={every}"]).sim
    sim.dt = dt
    if ok:
        validate(sim)
    else:
        with pytest.raises(ConfigError, match="sim.timeseries.every_s"):
            validate(sim)


def test_series_counts_arrivals_inside_the_radius_and_an_empty_sky_as_nan():
    """Step 0: two aircraft end 150 m (on the radius: not arrived, as the airspace removes
    only those inside it) and 100 m from their destinations; step 1: nobody airborne."""
    cfg = compose(["sim=airspace", "sim.timeseries.every_s=1"])
    rec = Recorder(cfg.sim)
    sim = SimpleNamespace(ids=np.arange(2), t=0, _next=2, nmac=SimpleNamespace(pair_steps=0))
    rec.step(sim, np.full(2, COC), np.array([-1, -1]), np.array([200.0, 150.0]),
             np.array([150.0, 100.0]), 150.0)
    sim = SimpleNamespace(ids=np.empty(0, np.int64), t=1, _next=2,
                          nmac=SimpleNamespace(pair_steps=0))
    e = np.empty(0)
    rec.step(sim, np.empty(0, np.int64), np.empty(0, np.int64), e, e, 150.0)
    ts = rec.series()
    assert ts["arrivals"].tolist() == [1, 1] and ts["airborne"].tolist() == [2, 0]
    assert ts["mean_dest_dist_m"].iloc[0] == pytest.approx(175.0)
    assert np.isnan(ts["mean_dest_dist_m"].iloc[1])


def test_a_cas_without_a_table_or_network_has_empty_keys_for_them():
    """The key columns hold "" (not None) where nothing is flown: stored keys compare and
    hash as before (a None would move every No CAS, MVP and VICAS result key)."""
    for cas, table, network in (("nocas", False, False), ("mvp", False, False),
                                ("vicas_multi", True, False), ("corrected_closest", True, True)):
        keys = results.result_keys(compose([f"cas={cas}"]))
        assert all(isinstance(v, str) for v in keys.values()), keys
        assert (keys["table_key"] != "") == table and (keys["network_key"] != "") == network
