"""Airspace simulator: kinematics, steering, observations, and NoCAS against independent
estimates (a brute-force reference simulator and the geometry of random straight flights)."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from dac.cas.base import NoCAS
from dac.core.config import compose
from dac.core.geometry import wrap_pi
from dac.sim.airspace import Airspace, Traffic, draw_traffic, takeoff_mean
from dac.sim.traffic import Kinematics, observe, sense_pairs
from dac.table.grid import Grid
from dac.table.mdp import ACTION_NAMES, COC, PairwiseModel


@pytest.fixture(scope="module")
def cfg():
    return compose(["cas=nocas", "sim=airspace"])


def kin_of(cfg):
    return Kinematics.from_config(cfg)


# ---------------------------------------------------------------- kinematics and steering

def test_turn_at_10_deg_s_for_9_s_is_a_left_quarter_turn(cfg):
    kin = kin_of(cfg)
    xy, heading, speed = np.zeros((1, 2)), np.zeros(1), np.full(1, 50.0)
    dest = np.array([[1e6, 0.0]])
    for _ in range(9):
        heading = kin.new_headings(xy, heading, dest, np.array([ACTION_NAMES.index("SL")]))
        xy = kin.move(xy, heading, speed)
    assert heading[0] == pytest.approx(np.pi / 2)
    assert xy[0, 1] > 0  # a positive (left) turn from east goes north
    # a full right turn for 9 s goes the other way
    h = np.zeros(1)
    for _ in range(9):
        h = kin.new_headings(np.zeros((1, 2)), h, dest, np.array([ACTION_NAMES.index("SR")]))
    assert h[0] == pytest.approx(1.5 * np.pi)


def test_single_aircraft_arrives_in_the_expected_number_of_steps(cfg):
    # 1000 m at 50 m/s, arrival within 150 m: after k steps it is 1000 - 50 k away,
    # first below 150 at k = 18
    traffic = Traffic(np.array([0]), np.array([[0.0, 0.0]]), np.array([[1000.0, 0.0]]),
                      np.array([0.0]))
    c = cfg.copy()
    c.sim.n_initial = 0
    sim = Airspace(c, NoCAS(), traffic)
    for _ in range(17):
        sim.step()
    assert sim.n == 1
    sim.step()
    assert sim.n == 0
    s = sim.summary()
    assert s["flights_arrived"] == 1
    assert s["route_len_norm"] == pytest.approx((18 * 50 + 150) / 1000)
    assert s["flight_hours"] == pytest.approx(18 / 3600)


def test_coc_steers_at_10_deg_s_then_points_at_the_destination(cfg):
    kin = kin_of(cfg)
    bearing = np.deg2rad(45.0)
    dest = 1e7 * np.array([[np.cos(bearing), np.sin(bearing)]])  # far: bearing stays ~45 deg
    xy, heading = np.zeros((1, 2)), np.zeros(1)
    seen = []
    for _ in range(6):
        heading = kin.new_headings(xy, heading, dest, np.array([COC]))
        xy = kin.move(xy, heading, np.full(1, 50.0))
        seen.append(np.rad2deg(heading[0]))
    np.testing.assert_allclose(seen[:4], [10, 20, 30, 40], atol=1e-3)
    # error ~5 deg < 10 deg: points straight at the destination and stays there
    to_dest = np.rad2deg(np.arctan2(dest[0, 1] - xy[0, 1], dest[0, 0] - xy[0, 0]))
    assert seen[4] == pytest.approx(seen[5], abs=1e-4)
    assert seen[5] == pytest.approx(to_dest, abs=1e-4)
    # the destination behind-right: turns right (the shorter way)
    h = kin.new_headings(np.zeros((1, 2)), np.zeros(1), np.array([[-100.0, -1.0]]),
                         np.array([COC]))
    assert wrap_pi(h[0]) == pytest.approx(-np.deg2rad(10.0))


# ---------------------------------------------------------------- observations

def test_observations_of_hand_placed_pairs():
    # ownship at the origin heading north; A due west heading east; B dead ahead, head-on
    xy = np.array([[0.0, 0.0], [-100.0, 0.0], [0.0, 700.0]])
    heading = np.array([np.pi / 2, 0.0, -np.pi / 2])
    obs = observe(xy, heading, np.array([50.0, 45.0, 55.0]), xy, np.array([[0, 1], [0, 2]]),
                  both_directions=False)
    s = obs.states
    np.testing.assert_allclose(s[0], [100.0, np.pi / 2, 1.5 * np.pi, 50.0, 45.0], atol=1e-12)
    np.testing.assert_allclose(s[1], [700.0, 0.0, np.pi, 50.0, 55.0], atol=1e-12)
    # both directions: A sees the ownship dead ahead... to its left? A heads east, the
    # ownship is east of it: bearing 0, ownship heading north = +90 deg relative
    obs2 = observe(xy, heading, np.full(3, 50.0), xy, np.array([[0, 1]]))
    row = np.flatnonzero(obs2.own == 1)[0]
    np.testing.assert_allclose(obs2.states[row, :3], [100.0, 0.0, np.pi / 2], atol=1e-12)
    np.testing.assert_array_equal(obs2.counts, [1, 1, 0])


@pytest.mark.parametrize("action", range(6))
def test_simulator_step_agrees_with_the_pairwise_model(cfg, action):
    """Fly one step in the world frame and re-observe: the relative state must be the
    pairwise MDP's nominal successor (turn sign, turn-then-move order, angle conventions)."""
    kin = kin_of(cfg)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    assert np.all(model.sigma_offsets[0] == 0)
    rng = np.random.default_rng(action)
    for _ in range(20):
        xy = rng.uniform(-500, 500, size=(2, 2))
        heading = rng.uniform(0, 2 * np.pi, 2)
        speed = rng.uniform(40, 60, 2)
        # destinations straight ahead: under COC the ownship keeps flying straight (the
        # model's nominal COC turn is 0) and so does the intruder
        dest = xy + 1e7 * np.stack([np.cos(heading), np.sin(heading)], 1)
        obs0 = observe(xy, heading, speed, dest, np.array([[0, 1]]), both_directions=False)
        h1 = kin.new_headings(xy, heading, dest, np.array([action, COC]))
        xy1 = kin.move(xy, h1, speed)
        obs1 = observe(xy1, h1, speed, dest, np.array([[0, 1]]), both_directions=False)
        nxt, _ = model.next_states(obs0.states, action)
        expect = nxt[0, 0]
        got = obs1.states[0]
        np.testing.assert_allclose(got[[0, 3, 4]], expect[[0, 3, 4]], rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(wrap_pi(got[1:3] - expect[1:3]), 0.0, atol=1e-6)


def test_sense_pairs_matches_brute_force():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 5000, size=(300, 2))
    got = {tuple(p) for p in sense_pairs(xy, 1000.0)}
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d <= 1000.0, 1))
    assert got == set(zip(i.tolist(), j.tolist(), strict=True))


# ---------------------------------------------------------------- NoCAS vs references

def reference_airspace(traffic: Traffic, n_steps, speed, sensing, nmac_r, arrival_r,
                       max_turn, snap):
    """A plain per-aircraft loop with all-pairs distances: SPEC section 4 under No CAS."""
    air = []
    prev, pair_steps, events, aircraft_steps = set(), 0, 0, 0
    enc = [0] * 6
    arrived = {}
    nxt = 0
    for t in range(n_steps):
        while nxt < traffic.n and traffic.takeoff_step[nxt] == t:
            x, y = traffic.origin[nxt]
            air.append(dict(id=nxt, x=x, y=y, h=traffic.heading[nxt],
                            dx=traffic.dest[nxt][0], dy=traffic.dest[nxt][1], flown=0.0))
            nxt += 1
        aircraft_steps += len(air)
        inside = set()
        for a in range(len(air)):
            sensed = 0
            for b in range(len(air)):
                if a == b:
                    continue
                d = math.hypot(air[a]["x"] - air[b]["x"], air[a]["y"] - air[b]["y"])
                sensed += d <= sensing
                if a < b and d < nmac_r:
                    inside.add(frozenset((air[a]["id"], air[b]["id"])))
            if sensed:
                enc[min(sensed, 6) - 1] += 1
        pair_steps += len(inside)
        events += len(inside - prev)
        prev = inside
        for ac in air:
            bearing = math.atan2(ac["dy"] - ac["y"], ac["dx"] - ac["x"])
            err = (bearing - ac["h"] + math.pi) % (2 * math.pi) - math.pi
            ac["h"] = bearing if abs(err) < snap else ac["h"] + math.copysign(max_turn, err)
            ac["x"] += speed * math.cos(ac["h"])
            ac["y"] += speed * math.sin(ac["h"])
            ac["flown"] += speed
        keep = []
        for ac in air:
            if math.hypot(ac["dx"] - ac["x"], ac["dy"] - ac["y"]) < arrival_r:
                arrived[ac["id"]] = ac["flown"]
            else:
                keep.append(ac)
        air = keep
    return dict(pair_steps=pair_steps, events=events, aircraft_steps=aircraft_steps,
                enc=enc, arrived=arrived)


def test_nocas_matches_brute_force_reference():
    c = compose(["cas=nocas", "sim.square_m=2000", "sim.n_initial=20", "rate=500",
                 "sim.duration_s=300", "seed=4"])
    sim = Airspace(c, NoCAS()).run()
    ref = reference_airspace(sim.traffic, sim.n_steps, 50.0, 1000.0, 150.0, 150.0,
                             np.deg2rad(10.0), np.deg2rad(10.0))
    assert ref["pair_steps"] > 20 and ref["events"] > 5  # the case exercises NMACs
    assert sim.nmac.pair_steps == ref["pair_steps"]
    assert sim.nmac.events == ref["events"]
    assert sim.aircraft_steps == ref["aircraft_steps"]
    np.testing.assert_array_equal(sim.enc_counts, ref["enc"])
    ids = np.concatenate(sim.arrived_ids)
    flown = np.concatenate(sim.arrived_flown)
    assert set(ids.tolist()) == set(ref["arrived"])
    np.testing.assert_allclose(flown, [ref["arrived"][i] for i in ids.tolist()])


def straight_flight_estimate(square, rate, dt, speed, arrival, nmac_r, rng, m=400_000):
    """NMAC pair-steps per aircraft-step of straight flights in steady state, from geometry.

    Flights are a Poisson process in time, so at any step the airborne aircraft are
    independent draws of "a flight at a uniformly chosen step of its life": the expected
    pairs inside r are N^2/2 P(|X - Y| < r), per aircraft N/2 P(|X - Y| < r), with N the mean
    airborne count (take-off rate x mean steps airborne).
    """
    o = rng.uniform(0, square, size=(m, 2))
    d = rng.uniform(0, square, size=(m, 2))
    L = np.hypot(*(d - o).T)
    # observed at distances L, L - v dt, ... while >= arrival radius (then one last step)
    steps = np.maximum(1, np.floor((L - arrival) / (speed * dt)) + 1)
    n_mean = takeoff_mean(rate, square, dt) * steps.mean()
    pick = rng.choice(m, size=2 * 60_000, p=steps / steps.sum())
    k = np.floor(rng.uniform(0, 1, pick.size) * steps[pick])
    u = (d[pick] - o[pick]) / np.maximum(L[pick], 1e-12)[:, None]
    pos = o[pick] + (k * speed * dt)[:, None] * u
    x, y = pos[:60_000], pos[60_000:]
    p_close = cKDTree(x).count_neighbors(cKDTree(y), nmac_r) / (x.shape[0] * y.shape[0])
    return 0.5 * n_mean * p_close, n_mean


def test_nocas_nmac_rate_matches_straight_flight_geometry():
    warm, blocks, block = 300, 10, 200
    c = compose(["cas=nocas", "rate=60", "sim.n_initial=0", "sim.initial_heading=destination",
                 f"sim.duration_s={warm + blocks * block}", "seed=11"])
    sim = Airspace(c, NoCAS())
    infos = [sim.step() for _ in range(sim.n_steps)][warm:]
    pairs = np.array([i.nmac_pairs for i in infos]).reshape(blocks, block).sum(1)
    air = np.array([i.airborne for i in infos]).reshape(blocks, block).sum(1)
    ratio = pairs.sum() / air.sum()
    se = np.std(pairs / air, ddof=1) / np.sqrt(blocks)
    est, n_mean = straight_flight_estimate(10000.0, 60.0, 1.0, 50.0, 150.0, 150.0,
                                           np.random.default_rng(0))
    assert air.mean() / block == pytest.approx(n_mean, rel=0.05)
    assert abs(ratio - est) < 4 * se + 0.02 * est, (ratio, est, se)
    # and in the paper's unit (x 1e3) it is in the range of the paper's No CAS at rate 60
    assert 60 < 1e3 * est < 110


def test_common_random_numbers_traffic_ignores_the_cas(cfg):
    class Turner:
        name = "turner"

        def advise(self, obs):
            return np.zeros(obs.n, dtype=int)  # always SR

    c = compose(["rate=30", "sim.duration_s=200", "seed=5", "cas=nocas"])
    a = Airspace(c, NoCAS()).run()
    b = Airspace(c, Turner()).run()
    for f in ("takeoff_step", "origin", "dest", "heading"):
        np.testing.assert_array_equal(getattr(a.traffic, f), getattr(b.traffic, f))
    assert a.summary()["flights_created"] == b.summary()["flights_created"]
    assert a.summary()["route_len_norm"] != b.summary()["route_len_norm"]
    # a different seed draws different traffic
    other = draw_traffic(c.sim, c.rate, 6, a.n_steps)
    assert other.n != a.traffic.n or not np.array_equal(other.origin, a.traffic.origin)


@pytest.mark.slow
@pytest.mark.parametrize("rate, paper_mean, paper_se", [(5, 12.07, 0.82), (60, 85.52, 0.85)])
def test_nocas_full_runs_reproduce_the_papers_no_cas_row(rate, paper_mean, paper_se):
    """Full 5000 s runs, 3 seeds: the paper's No CAS NMAC rate ("geometry alone")."""
    from dac.sim import run_experiment
    from dac.sim.metrics import mean_se

    vals = [run_experiment(compose(["cas=nocas", f"rate={rate}", f"seed={s}"]))
            ["nmac_paper"].iloc[0] for s in range(3)]
    mean, se = mean_se(vals)
    assert abs(mean - paper_mean) < 3 * np.hypot(se, paper_se), (mean, se)
