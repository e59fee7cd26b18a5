"""Stress test, alert frequency, policy slices and trajectories (SPEC sections 5 and 6)."""

import numpy as np
import pytest

from dac.cas.base import NoCAS
from dac.core.config import ConfigError, compose
from dac.sim import run_experiment
from dac.sim.episodes import EpisodeBatch
from dac.sim.stress import draw_episodes
from dac.sim.traffic import Kinematics
from dac.table.mdp import COC


class AlertWithin:
    """Alerts (SR) whenever an intruder is closer than `radius` (a stand-in with a known
    answer)."""

    name = "alert_within"

    def __init__(self, radius):
        self.radius = radius

    def advise(self, obs):
        adv = np.full(obs.n, COC)
        close = obs.own[obs.states[:, 0] < self.radius]
        adv[close] = 0
        return adv


class CountIntruders:
    name = "count"

    def advise(self, obs):
        return np.minimum(obs.counts, 5)


def test_head_on_pair_nmac_step_and_severity():
    cfg = compose(["sim=stress"])
    kin = Kinematics.from_config(cfg)
    # closing at 100 m/s from 4000 m: separation 4000 - 100 t, first below 150 m at t = 39
    xy = np.array([[[-2000.0, 0.0], [2000.0, 0.0]]])
    heading = np.array([[0.0, np.pi]])
    dest = np.array([[[2000.0, 0.0], [-2000.0, 0.0]]])
    batch = EpisodeBatch(kin, xy, heading, dest, 50.0, 1000.0, 150.0, 80.0, 300)
    res = batch.run(NoCAS())
    assert res.nmac[0] and res.steps[0] == 39
    assert res.nmac_dist[0] == pytest.approx(100.0)
    assert 1 - res.nmac_dist[0] / 150 == pytest.approx(1 / 3)
    assert res.closing_sum[0] / res.aircraft_steps[0] == pytest.approx(1.0)
    assert not res.all_arrived[0]


def test_parallel_pair_arrives_and_resolution_time():
    cfg = compose(["sim=stress"])
    kin = Kinematics.from_config(cfg)
    # two aircraft 500 m apart flying 1000 m east: arrive (within 80 m) after 19 steps
    xy = np.array([[[0.0, 0.0], [0.0, 500.0]]])
    dest = np.array([[[1000.0, 0.0], [1000.0, 500.0]]])
    res = EpisodeBatch(kin, xy, np.zeros((1, 2)), dest, 50.0, 1000.0, 150.0, 80.0,
                       300).run(NoCAS())
    assert res.all_arrived[0] and not res.nmac[0] and res.steps[0] == 19
    assert res.min_sep[0] == pytest.approx(500.0)


def test_episodes_in_a_batch_do_not_see_each_other():
    """Two identical head-on episodes stacked at the same place: each must give exactly
    the result it gives alone (pairs exist only within an episode)."""
    cfg = compose(["sim=stress"])
    kin = Kinematics.from_config(cfg)
    xy = np.array([[[-2000.0, 0.0], [2000.0, 0.0]], [[-2000.0, 30.0], [2000.0, 30.0]]])
    heading = np.array([[0.0, np.pi], [0.0, np.pi]])
    dest = xy[:, ::-1].copy()
    res = EpisodeBatch(kin, xy, heading, dest, 50.0, 1000.0, 150.0, 80.0, 300).run(NoCAS())
    np.testing.assert_array_equal(res.steps, [39, 39])
    np.testing.assert_allclose(res.nmac_dist, [100.0, 100.0])


def test_stress_geometry():
    sim = compose(["sim=stress"]).sim
    xy, heading, dest = draw_episodes(sim, 5, 400, np.random.default_rng(0))
    r0 = np.linalg.norm(xy, axis=-1)
    r1 = np.linalg.norm(dest, axis=-1)
    assert r0.min() >= 2000 - 1e-9 and r0.max() <= 4000 + 1e-9
    assert r1.min() >= 2000 - 1e-9 and r1.max() <= 4000 + 1e-9
    ang = np.arctan2(xy[..., 1], xy[..., 0])
    step = 2 * np.pi / 50
    np.testing.assert_allclose(np.mod(ang / step + 0.5, 1) - 0.5, 0, atol=1e-9)
    # destination on the opposite side, initial heading towards the centre
    far = np.arctan2(dest[..., 1], dest[..., 0])
    np.testing.assert_allclose(np.cos(far - ang), -1, atol=1e-9)
    np.testing.assert_allclose(np.cos(heading - ang), -1, atol=1e-9)
    a, b = np.triu_indices(5, 1)
    assert np.linalg.norm(xy[:, a] - xy[:, b], axis=-1).min() >= 150


def test_stress_rows_and_common_random_numbers():
    cfg = compose(["sim=stress", "cas=nocas", "sim.episodes=300", "sim.n_aircraft=[2,4]"])
    df = run_experiment(cfg)
    assert list(df["n_aircraft"]) == [2, 4]
    for col in ("cas", "n_aircraft", "seed", "episodes", "p_nmac", "p_nmac_se",
                "severity_mean", "v_closing_ratio", "resolution_time_s", "wall_s"):
        assert col in df
    assert (df["episodes"] == 300).all()
    # under No CAS every aircraft flies straight at its destination
    np.testing.assert_allclose(df["v_closing_ratio"], 1.0)
    assert df["p_nmac"].iloc[1] > df["p_nmac"].iloc[0] > 0
    p = df["p_nmac"].to_numpy()
    np.testing.assert_allclose(df["p_nmac_se"], np.sqrt(p * (1 - p) / 300))
    assert ((df["severity_mean"] > 0) & (df["severity_mean"] < 1)).all()
    # the same episodes whatever the CAS: a CAS that never sees anything within 0 m is No CAS
    df2 = run_experiment(cfg, cas=AlertWithin(0.0))
    np.testing.assert_array_equal(df["p_nmac"], df2["p_nmac"])


def test_stress_bad_input():
    with pytest.raises(ConfigError, match="sim.n_aircraft"):
        run_experiment(compose(["sim=stress", "cas=nocas", "sim.n_aircraft=1"]))
    with pytest.raises(ConfigError, match="sim.n_aircraft"):
        run_experiment(compose(["sim=stress", "cas=nocas", "sim.n_aircraft=[3,1]"]))


def test_alert_frequency_of_a_known_rule():
    """Intruders uniform by area in the 1000 m disc: the chance that one of k is within
    500 m is 1 - (1 - 1/4)^k."""
    cfg = compose(["sim=alerts", "cas=nocas", "sim.samples=20000", "sim.n_intruders=[1,3]"])
    df = run_experiment(cfg, cas=AlertWithin(500.0))
    expect = 1 - 0.75 ** np.array([1, 3])
    se = np.sqrt(expect * (1 - expect) / 20000)
    assert np.all(np.abs(df["alert_freq"].to_numpy() - expect) < 4 * se)
    assert (run_experiment(cfg)["alert_freq"] == 0).all()


def test_policy_slice_senses_within_range_only():
    cfg = compose(["sim=slices", "cas=nocas", "sim.cells=11"])
    df = run_experiment(cfg, cas=CountIntruders())
    assert len(df) == 121
    # fixed intruders at 721 m and 781 m are sensed; the free one only within 1000 m
    r = np.hypot(df["x"], df["y"])
    np.testing.assert_array_equal(df["advisory"], np.where(r <= 1000.0, 3, 2))


def test_trajectories_nocas_three_way_nmac():
    cfg = compose(["sim=trajectories", "cas=nocas"])
    df = run_experiment(cfg)
    assert set(df["aircraft"]) == {0, 1, 2}
    assert df["nmac"].all() and df["min_sep"].iloc[0] < 150
    last = df[df["t"] == df["t"].max()]
    assert last["arrived"].all()
    flown = df[(df["t"] > 0) & (df["advisory"] >= 0)]  # steps an aircraft was still flying
    assert len(flown) > 200 and (flown["action"] == "COC").all()
