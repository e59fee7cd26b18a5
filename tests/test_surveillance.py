"""dac.sim.surveillance: the reports each ownship gets (noise of the configured mean and
spread, latency of exactly k steps, dropout at the configured rate, held reports that age out),
unequipped flights that never deviate, and the airspace with ideal surveillance unchanged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dac.cas.base import TableCAS
from dac.core.config import ConfigError, compose
from dac.sim.airspace import Airspace
from dac.sim.surveillance import Surveillance, SurveillanceModel, draw_equipped

DT, SPEED, RANGE = 1.0, 50.0, 1000.0


def _intruder_xy(obs, k=0):
    """The intruder position a report puts at pair row k: own xy + rho (cos, sin) of the
    bearing own heading + theta."""
    rho, theta = obs.states[k, 0], obs.states[k, 1]
    own = obs.own[k]
    bearing = obs.heading[own] + theta
    return obs.xy[own] + rho * np.array([np.cos(bearing), np.sin(bearing)])


def _two(x_intruder=500.0, t=0.0):
    """Own at the origin heading east, an intruder flying north at x, y = 50 t."""
    xy = np.array([[0.0, 0.0], [x_intruder, SPEED * t]])
    heading = np.array([0.0, np.pi / 2])
    speed = np.full(2, SPEED)
    dest = np.array([[5000.0, 0.0], [x_intruder, 5000.0]])
    return xy, heading, speed, dest, np.hypot(*(dest - xy).T), np.array([0, 1])


def _surv(**kw) -> Surveillance:
    return Surveillance(SurveillanceModel(**kw), RANGE, SPEED, DT, seed=0)


def test_position_noise_has_zero_mean_and_the_configured_spread():
    s = _surv(pos_sigma_m=20.0)
    seen = []
    for _ in range(3000):
        obs = s.observe(*_two())
        row = int(np.flatnonzero(obs.own == 0)[0])
        seen.append(_intruder_xy(obs, row))
    err = np.array(seen) - np.array([500.0, 0.0])
    assert np.abs(err.mean(axis=0)).max() < 3 * 20.0 / np.sqrt(3000)
    assert err.std(axis=0) == pytest.approx([20.0, 20.0], rel=0.06)


def test_heading_and_speed_noise_have_the_configured_spread():
    s = _surv(heading_sigma_deg=4.0, speed_sigma_ms=2.0)
    psi, v = [], []
    for _ in range(3000):
        obs = s.observe(*_two())
        row = int(np.flatnonzero(obs.own == 0)[0])
        psi.append(obs.states[row, 2])
        v.append(obs.states[row, 4])
    assert np.std(np.rad2deg(psi)) == pytest.approx(4.0, rel=0.06)
    assert np.mean(np.rad2deg(psi)) == pytest.approx(90.0, abs=0.3)
    assert np.std(v) == pytest.approx(2.0, rel=0.06) and np.mean(v) == pytest.approx(SPEED,
                                                                                   abs=0.2)


def test_a_report_is_exactly_k_steps_old():
    k = 3
    s = _surv(latency_steps=k)
    for t in range(10):
        obs = s.observe(*_two(t=float(t)))
        if t < k:
            assert obs.states.shape[0] == 0          # no report is k steps old yet
            continue
        row = int(np.flatnonzero(obs.own == 0)[0])
        assert _intruder_xy(obs, row) == pytest.approx([500.0, SPEED * (t - k)], abs=1e-9)


def test_dropout_happens_at_the_configured_rate():
    s = _surv(dropout_p=0.3)
    received = [int(np.count_nonzero(s.observe(*_two()).own == 0)) for _ in range(4000)]
    missing = 1 - np.mean(received)
    assert missing == pytest.approx(0.3, abs=3 * np.sqrt(0.3 * 0.7 / 4000))


def test_a_held_report_is_kept_for_hold_steps_then_ages_out():
    s = _surv()
    obs = s.observe(*_two(t=0.0))
    assert 0 in obs.own                                   # received at t = 0
    s.model = dataclasses.replace(s.model, dropout_p=1.0, hold_steps=2)   # every report lost
    for t in (1, 2):
        obs = s.observe(*_two(t=float(t)))
        row = int(np.flatnonzero(obs.own == 0)[0])
        assert _intruder_xy(obs, row) == pytest.approx([500.0, 0.0], abs=1e-9)   # the old one
    assert 0 not in s.observe(*_two(t=3.0)).own           # older than hold_steps: not sensed


def test_sensing_is_decided_by_the_reported_position():
    """Latency 3: at t = 3 the intruder is truly at (990, 150), 1001 m away (outside the
    1000 m range), but its report is of t = 0, (990, 0), 990 m away: sensed. Flying towards
    the range instead, the report lags behind and the intruder is sensed 3 steps late."""
    s = _surv(latency_steps=3)
    for t in range(4):
        obs = s.observe(*_two(x_intruder=990.0, t=float(t)))
    assert np.hypot(990.0, 150.0) > RANGE and 0 in obs.own
    s = _surv(latency_steps=3)
    first = None
    for t in range(12):
        xy, heading, speed, dest, prev, ids = _two(x_intruder=0.0, t=float(t))
        xy[1, 1] = 1300.0 - SPEED * t                    # closing from 1300 m, 50 m a step
        if 0 in s.observe(xy, heading, speed, dest, prev, ids).own and first is None:
            first = t
    assert first == 6 + 3                      # truly within 1000 m from t = 6


def test_the_equipped_draw_has_the_configured_share_and_depends_on_the_seed_alone():
    eq = draw_equipped(20000, 0.3, seed=4)
    assert 1 - eq.mean() == pytest.approx(0.3, abs=0.01)
    assert (draw_equipped(20000, 0.3, seed=4) == eq).all()
    assert not (draw_equipped(20000, 0.3, seed=5) == eq).all()


@pytest.fixture(scope="module")
def run_cfg(small_outputs):
    return compose(["sim=airspace", "cas=vicas_multi", "mdp=small", "rate=40",
                    "sim.duration_s=300", "seed=2", "backend=numpy",
                    f"paths.outputs={small_outputs}"])


def _run(cfg, table, force_reports=False):
    sim = Airspace(cfg, TableCAS("vicas_multi", table, "min"))
    if force_reports:    # the report path with ideal reports: the same as the plain path
        sim.surveillance = Surveillance(SurveillanceModel(), sim.sensing_range, sim.speed,
                                        float(cfg.sim.dt), int(cfg.seed))
    return sim.run().summary()


def test_ideal_reports_give_the_plain_airspace_run(run_cfg, small_table):
    plain, reports = _run(run_cfg, small_table), _run(run_cfg, small_table, True)
    assert plain["alert_frac"] > 0
    assert reports == plain


def test_unequipped_flights_never_deviate(run_cfg, small_table):
    from omegaconf import OmegaConf

    none = OmegaConf.merge(run_cfg, {"sim": {"equipage": {"fraction": 1.0}}})
    nocas = OmegaConf.merge(run_cfg, {"cas": {"name": "nocas"}})
    bare = _run(none, small_table)
    from dac.cas.base import NoCAS

    ref = Airspace(nocas, NoCAS()).run().summary()
    assert bare["alert_frac"] == 0
    for k in ("nmac_paper", "route_len_norm", "flights_arrived", "mean_airborne"):
        assert bare[k] == ref[k]
    half = _run(OmegaConf.merge(run_cfg, {"sim": {"equipage": {"fraction": 0.5}}}),
                small_table)
    assert 0 < half["alert_frac"] < _run(run_cfg, small_table)["alert_frac"]
    split = [half[f"nmac_pair_steps_{k}"] for k in ("equipped", "mixed", "unequipped")]
    assert sum(split) == half["nmac_pair_steps"]


def test_bad_surveillance_values_name_the_key():
    from dac.sim.airspace import validate

    for key, value in (("pos_sigma_m", -1.0), ("dropout_p", 1.0), ("latency_steps", 1.5)):
        cfg = compose(["sim=airspace", f"sim.surveillance.{key}={value}"]) \
            if key != "latency_steps" else None
        if cfg is None:
            from omegaconf import OmegaConf

            cfg = compose(["sim=airspace"])
            OmegaConf.update(cfg, "sim.surveillance.latency_steps", 1.5, force_add=True)
        with pytest.raises(ConfigError, match=f"sim.surveillance.{key}"):
            validate(cfg)


def test_the_stress_test_flies_with_reports_and_ideal_reports_change_nothing(small_outputs,
                                                                            small_table):
    """A stress batch on the report path with ideal reports gives the exact outcome of the
    plain batch; degraded reports change it (and run)."""
    from dac.sim.episodes import EpisodeBatch
    from dac.sim.stress import draw_episodes
    from dac.sim.traffic import Kinematics

    cfg = compose(["sim=stress", "mdp=small", f"paths.outputs={small_outputs}", "backend=numpy"])
    sim = cfg.sim
    cas = TableCAS("vicas_multi", small_table, "min")
    xy, heading, dest = draw_episodes(sim, 4, 40, np.random.default_rng(0))

    def batch(model):
        surv = None if model is None else Surveillance(model, sim.sensing_range, sim.speed,
                                                       sim.dt, (0, 4, 0))
        return EpisodeBatch(Kinematics.from_config(cfg), xy, heading, dest, sim.speed,
                            sim.sensing_range, sim.nmac_radius, sim.arrival_radius,
                            sim.max_steps, backend="numpy", surveillance=surv).run(cas)

    plain, ideal = batch(None), batch(SurveillanceModel())
    for field in dataclasses.fields(plain):
        assert np.array_equal(getattr(plain, field.name), getattr(ideal, field.name),
                              equal_nan=True), field.name
    noisy = batch(SurveillanceModel.from_config(compose(["sim=stress",
                                                         "sim/surveillance=degraded"]).sim))
    assert not np.array_equal(noisy.min_sep, plain.min_sep)


def test_a_dotted_surveillance_level_is_the_group_choice():
    from dac.cli.entry import expand_all

    assert expand_all(["sim.surveillance=adsb", "sim.surveillance.pos_sigma_m=5.0"]) == [
        "sim/surveillance=adsb", "sim.surveillance.pos_sigma_m=5.0"]
    assert expand_all(["-m", "sim.surveillance=ideal,degraded"])[-1] == \
        "sim/surveillance=ideal,degraded"
