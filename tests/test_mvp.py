"""The `mvp` CAS: closest-approach geometry on hand-worked pairs, MVP resolution, variants,
and a smoke cell of every experiment."""

from __future__ import annotations

import numpy as np
import pytest

from dac.cas.base import make_cas
from dac.cas.mvp import closest_approach, in_conflict, mvp_cas
from dac.core.config import ConfigError, compose
from dac.sim import run_experiment
from dac.sim.episodes import EpisodeBatch
from dac.sim.traffic import Kinematics, decide, observe
from dac.table.mdp import COC


@pytest.fixture(scope="module")
def cfg():
    return compose(["cas=mvp", "sim=trajectories"])


def cpa_of(own_xy, own_hdg_deg, int_xy, int_hdg_deg, v=50.0, radius=180.0):
    """Closest approach of one ownship -> intruder pair, via the observations."""
    xy = np.array([own_xy, int_xy], dtype=float)
    hdg = np.deg2rad([own_hdg_deg, int_hdg_deg])
    obs = observe(xy, hdg, np.full(2, v), xy + 1.0, [[0, 1]], both_directions=False)
    from dac.cas.mvp import relative_vectors
    return closest_approach(*relative_vectors(obs.states), radius)


def test_head_on_cpa():
    # 1000 m apart, closing at 100 m/s: CPA at 10 s, distance 0, zone entered at 8.2 s
    c = cpa_of((0, 0), 0, (1000, 0), 180)
    assert c.t_cpa[0] == pytest.approx(10.0)
    assert c.d_cpa[0] == pytest.approx(0.0, abs=1e-9)
    assert c.t_in[0] == pytest.approx(10.0 - 180.0 / 100.0)
    assert c.t_out[0] == pytest.approx(10.0 + 180.0 / 100.0)


def test_head_on_with_offset():
    # intruder 100 m to the left of the ownship's track: miss distance 100 m
    c = cpa_of((0, 0), 0, (1000, 100), 180)
    assert c.t_cpa[0] == pytest.approx(10.0)
    assert c.d_cpa[0] == pytest.approx(100.0)


def test_crossing_at_90_degrees():
    # ownship east from the origin, intruder north from (500, -500): both reach (500, 0) at
    # 10 s. Relative velocity (-50, 50), relative position (500, -500): t_cpa = 10 s, d = 0.
    c = cpa_of((0, 0), 0, (500, -500), 90)
    assert c.t_cpa[0] == pytest.approx(10.0)
    assert c.d_cpa[0] == pytest.approx(0.0, abs=1e-9)
    # intruder starting 100 m later: relative position (500, -600); CPA distance is the
    # perpendicular component 100/sqrt(2) m, at t = (25000 + 30000) / 5000 = 11 s
    c = cpa_of((0, 0), 0, (500, -600), 90)
    assert c.t_cpa[0] == pytest.approx(11.0)
    assert c.d_cpa[0] == pytest.approx(100.0 / np.sqrt(2.0))


def test_parallel_same_speed_keeps_distance():
    # no relative motion: CPA is now; inside the zone for ever or never
    c = cpa_of((0, 0), 30, (0, 150), 30)
    assert c.t_cpa[0] == 0.0 and c.d_cpa[0] == pytest.approx(150.0)
    assert in_conflict(c, 10.0)[0]              # 150 < 180: a loss of separation
    c = cpa_of((0, 0), 30, (0, 400), 30)
    assert c.d_cpa[0] == pytest.approx(400.0)
    assert not in_conflict(c, 10.0)[0]


def test_diverging_pair_is_not_in_conflict():
    # back to back, 300 m apart and flying apart: CPA in the past
    c = cpa_of((0, 0), 180, (300, 0), 0)
    assert c.t_cpa[0] < 0
    assert not in_conflict(c, 100.0)[0]


def test_lookahead_bounds_the_conflict():
    # head-on at 1000 m: zone entered at 8.2 s; a conflict with a 10 s look-ahead, not with 5 s
    c = cpa_of((0, 0), 0, (1000, 0), 180)
    assert in_conflict(c, 10.0)[0]
    assert not in_conflict(c, 5.0)[0]


def head_on(cfg, gap=1000.0):
    xy = np.array([[0.0, 0.0], [gap, 0.0]])
    hdg = np.array([0.0, np.pi])
    dest = np.array([[gap + 3000.0, 0.0], [-3000.0, 0.0]])
    return xy, hdg, dest


def test_symmetric_head_on_turns_to_opposite_sides_and_clears(cfg):
    cas = make_cas(cfg)
    xy, hdg, dest = head_on(cfg, gap=900.0)
    obs = observe(xy, hdg, np.full(2, 50.0), dest, [[0, 1]])
    adv, rate = decide(cas, obs)
    assert (adv != COC).all()
    # each turns left in its own frame (positive rate), equally: opposite sides of the line
    assert rate[0] > 0 and rate[1] > 0
    assert rate[0] == pytest.approx(rate[1])
    # fly it: the pair never enters the NMAC radius, and passes clear of the zone
    batch = EpisodeBatch(Kinematics.from_config(cfg), xy[None], hdg[None], dest[None], 50.0,
                         cfg.sim.sensing_range, cfg.sim.nmac_radius, cfg.sim.arrival_radius,
                         300, stop_at_nmac=False)
    ys = []
    res = batch.run(cas, lambda b: ys.append(b.xy[:, 1].copy()))
    ys = np.array(ys)
    assert res.min_sep[0] > cfg.sim.nmac_radius
    assert res.min_sep[0] > 0.9 * cas.radius
    # the ownship (eastbound) went north, the intruder (westbound) south
    assert ys[:, 0].max() > 50.0 and ys[:, 1].min() < -50.0
    assert res.all_arrived[0]
    # under No CAS the same pair collides
    nocas = make_cas(compose(["cas=nocas", "sim=trajectories"]))
    batch = EpisodeBatch(Kinematics.from_config(cfg), xy[None], hdg[None], dest[None], 50.0,
                         cfg.sim.sensing_range, cfg.sim.nmac_radius, cfg.sim.arrival_radius,
                         300, stop_at_nmac=False)
    assert batch.run(nocas).min_sep[0] < cfg.sim.nmac_radius


def test_outside_lookahead_gets_coc(cfg):
    cas = make_cas(cfg)
    # head-on 1000 m apart enters the zone after (1000 - 180) / 100 = 8.2 s
    xy, hdg, dest = head_on(cfg, gap=1000.0)
    near = observe(xy, hdg, np.full(2, 50.0), dest, [[0, 1]])
    assert (decide(cas, near)[0] != COC).all()
    short = mvp_cas(compose(["cas=mvp", "cas.lookahead_s=5"]))
    adv, rate = decide(short, near)
    assert (adv == COC).all() and np.isnan(rate).all()
    # and an aircraft that senses nobody is clear of conflict
    alone = observe(xy[:1], hdg[:1], np.full(1, 50.0), dest[:1], np.empty((0, 2)))
    assert decide(cas, alone)[0][0] == COC


def test_quantised_variant_gives_advisory_rates():
    cfg = compose(["cas=mvp", "cas.variant=quantised"])
    cas = make_cas(cfg)
    rates = np.deg2rad(np.asarray(cfg.mdp.turn_rates_deg_s, dtype=float))
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 1500, size=(40, 2))
    hdg = rng.uniform(0, 2 * np.pi, size=40)
    pairs = np.array([(i, j) for i in range(40) for j in range(i + 1, 40)])
    obs = observe(xy, hdg, np.full(40, 50.0), xy + 2000.0, pairs, sensing_range=1000.0)
    adv, rate = decide(cas, obs)
    alert = adv != COC
    assert alert.any()
    assert np.all(rate[alert] == rates[adv[alert]])
    # the continuous variant on the same encounters: same alerts, its own rates, and the
    # advisory is the nearest one
    cont = make_cas(compose(["cas=mvp"]))
    adv_c, rate_c = decide(cont, obs)
    assert np.array_equal(adv_c != COC, alert)
    nearest = np.argmin(np.abs(rate_c[alert, None] - rates[None]), axis=1)
    assert np.array_equal(nearest, adv_c[alert])
    assert np.all(np.abs(rate_c[alert]) <= rates.max() + 1e-12)
    assert not np.all(np.isin(rate_c[alert], rates))


def test_bad_variant_names_the_key():
    with pytest.raises(ConfigError, match="cas.variant"):
        mvp_cas(compose(["cas=mvp", "cas.variant=smooth"]))


@pytest.mark.parametrize("sim, overrides", [
    ("airspace", ["sim.duration_s=60", "sim.n_initial=40", "rate=40"]),
    ("stress", ["sim.n_aircraft=[2,3]", "sim.episodes=50"]),
    ("alerts", ["sim.n_intruders=[1,3]", "sim.samples=200"]),
    ("slices", ["sim.cells=11"]),
    ("trajectories", []),
])
@pytest.mark.parametrize("variant", ["continuous", "quantised"])
def test_smoke_every_experiment(sim, overrides, variant):
    cfg = compose(["cas=mvp", f"cas.variant={variant}", f"sim={sim}",
                   "sim.progress=false"] + overrides)
    df = run_experiment(cfg)
    assert len(df) and set(df["cas"]) == {"mvp"}
    if sim == "trajectories":
        # the scripted three-aircraft encounter is an NMAC under No CAS; MVP resolves it
        assert not df["nmac"].iloc[0]
    if sim == "alerts":
        assert (df["alert_freq"] > 0).all()
    if sim == "stress":
        assert (df["alert_frac"] > 0).all()


def test_kinematics_flies_a_given_turn_rate(cfg):
    kin = Kinematics.from_config(cfg)
    xy = np.zeros((3, 2))
    hdg = np.array([0.0, 1.0, 2.0])
    dest = np.array([[0.0, 5000.0]] * 3)
    adv = np.array([2, 0, COC])            # MAINTAIN, SR, COC
    rate = np.array([0.07, np.nan, np.nan])
    new = kin.new_headings(xy, hdg, dest, adv, rate)
    assert new[0] == pytest.approx(0.07 * kin.dt)                          # the given rate
    assert new[1] == pytest.approx(1.0 + kin.turn_rates[0] * kin.dt)       # NaN: SR's rate
    assert new[2] == pytest.approx(kin.new_headings(xy, hdg, dest, adv)[2])  # COC unchanged
    assert np.array_equal(kin.new_headings(xy, hdg, dest, adv, None),
                          kin.new_headings(xy, hdg, dest, adv))


def test_past_cpa_resume_holds_heading_until_past_cpa():
    """BlueSky's resume rule: after a conflict is resolved, keep the heading while the pair
    still converges; a pair that jumped (a new encounter) is forgotten."""
    def obs_of(xy, hdg_deg):
        xy = np.asarray(xy, float)
        dest = np.array([[5000.0, 0.0], [-5000.0, 0.0]])
        return observe(xy, np.deg2rad(hdg_deg), np.full(2, 50.0), dest, [[0, 1]])

    conflict = obs_of([[0, 0], [900, 0]], [0, 180])
    # both turned 30 deg to their left: miss distance 400 m (> 180 m), still converging
    resolved = obs_of([[50, 0], [850, 0]], [30, 210])
    jumped = obs_of([[3000, 0], [3800, 0]], [30, 210])
    v = 50.0 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])

    def flown(t):   # the resolved pair t seconds on along its new headings (CPA at 6.93 s)
        return obs_of([[50, 0] + t * v, [850, 0] - t * v], [30, 210])
    for rule, after in [("past_cpa", (2, COC, COC)), ("no_conflict", (COC, COC, COC))]:
        cas = mvp_cas(compose(["cas=mvp", f"cas.resume={rule}"]))
        assert (cas.advise(conflict) != COC).all()
        adv, rate = decide(cas, resolved)
        assert tuple(adv) == (after[0],) * 2
        if rule == "past_cpa":
            assert np.all(rate == 0.0)                     # MAINTAIN: keep the heading
            for t in range(1, 7):                          # converging: still held
                assert (cas.advise(flown(t)) == 2).all()
            assert (cas.advise(flown(7)) == COC).all()     # past CPA: resume
            cas.advise(conflict)
            assert (cas.advise(jumped) == COC).all()       # not the same encounter
        else:
            assert (adv == COC).all()
