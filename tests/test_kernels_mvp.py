"""The compiled MVP step (dac.cas.kernels_mvp via MVP.airspace_step) against the numpy reference
(sense_pairs -> observe -> MVP.command): the same sensed counts, NMAC pairs, nearest
intruders, conflict pairs, past_cpa memory and advisories; turn rates within 1e-9 rad/s (the
kernel rotates world-frame vectors by the ownship's heading where the reference goes through
numpy's arctan2 and SIMD cos/sin per pair, ~1e-12 relative apart)."""

import numba
import numpy as np
import pytest

from dac.cas.mvp import RESUMES, mvp_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace
from dac.sim.record import nearest_intruder
from dac.sim.traffic import observe, sense_pairs

pytest.importorskip("numba")

RATE_TOL = 1e-9   # rad/s
RANGE, NMAC = 1000.0, 150.0


def pair_set(pairs, ids=None):
    p = np.asarray(pairs).reshape(-1, 2)
    if ids is not None:
        p = ids[p]
    return set(map(tuple, p.tolist()))


def cases(resume, variant="continuous"):
    over = ["sim=airspace", "cas=mvp", f"cas.resume={resume}", f"cas.variant={variant}"]
    return (mvp_cas(compose([*over, "backend=numpy"])), mvp_cas(compose([*over, "backend=numba"])))


def reference_step(ref, xy, heading, speed, dest, ids):
    """(obs, advisory, rate, conflict pairs) of the numpy path."""
    obs = observe(xy, heading, speed, dest, sense_pairs(xy, RANGE), ids=ids, backend="numpy")
    _, conf = ref.detect(obs)
    adv, rate = ref.command(obs)
    return obs, adv, rate, np.column_stack([obs.own[conf], obs.intruder[conf]])


def assert_same(one, obs, adv, rate, conf, xy):
    np.testing.assert_array_equal(one.counts, obs.counts)
    np.testing.assert_array_equal(one.nearest, nearest_intruder(obs))
    d = xy[obs.own] - xy[obs.intruder]
    close = np.hypot(d[:, 0], d[:, 1]) < NMAC
    assert pair_set(one.close) == pair_set(np.column_stack([obs.own, obs.intruder])[close
                                                          & (obs.own < obs.intruder)])
    assert pair_set(one.conflicts) == pair_set(conf)
    np.testing.assert_array_equal(one.advisory, adv)
    np.testing.assert_array_equal(np.isnan(one.turn_rate), np.isnan(rate))
    ok = ~np.isnan(rate)
    assert np.abs(one.turn_rate[ok] - rate[ok]).max(initial=0.0) <= RATE_TOL


@pytest.mark.parametrize("resume", RESUMES)
@pytest.mark.parametrize("variant", ["continuous", "quantised"])
@pytest.mark.parametrize("id_kind", ["spaced", "scattered"])
def test_compiled_mvp_matches_numpy_on_random_airspaces(resume, variant, id_kind):
    """Several steps of the same random airspace (flown on by the reference's rates), so the
    past_cpa memory is exercised: its key set stays the reference's. The ids increase with
    the index, 3 apart (the kernel's id table), or are shuffled over 1e9 (its sorted-id
    search); each step the lowest and the highest id and a few others land, so remembered
    intruders go missing (at both ends of the table)."""
    rng = np.random.default_rng(7)
    ref, fast = cases(resume, variant)
    n = 500
    xy = rng.uniform(0, 5000.0, (n, 2))
    xy[:40] = xy[40:80] + rng.normal(0, 80.0, (40, 2))   # close pairs, losses of separation
    xy[80:84] = xy[84:88] + [[300.0, 0.0]]               # head-on pairs (d_cpa ~ 0)
    heading = rng.uniform(0, 2 * np.pi, n)
    heading[80:84] = 0.0
    heading[84:88] = np.pi
    speed = np.full(n, 50.0)
    dest = rng.uniform(0, 5000.0, (n, 2))
    ids = np.arange(n) * 3 + 5 if id_kind == "spaced" else \
        rng.permutation(n) * 2_000_000 + rng.integers(0, 1000, n)
    n_conf = n_hold = n_lost = 0
    for _ in range(6):
        obs, adv, rate, conf = reference_step(ref, xy, heading, speed, dest, ids)
        one = fast.airspace_step(xy, heading, speed, RANGE, NMAC, ids=ids, dest=dest)
        assert_same(one, obs, adv, rate, conf, xy)
        assert set(fast._keys.tolist()) == set(ref._keys.tolist())
        assert fast._keys.size == ref._keys.size        # and no entry twice
        n_conf += len(conf)
        n_hold += int(np.sum(rate == 0.0))
        rate = np.where(np.isnan(rate), 0.0, rate)
        heading = np.mod(heading + rate * 1.0, 2 * np.pi)
        xy = xy + 50.0 * np.column_stack([np.cos(heading), np.sin(heading)])
        # landings: the lowest and highest ids, and three of the close pairs
        land = np.zeros(ids.size, bool)
        land[[np.argmin(ids), np.argmax(ids), *rng.choice(40, 3, replace=False)]] = True
        n_lost += int(np.isin(fast._keys & ((1 << 31) - 1), ids[land]).sum())
        xy, heading, speed, dest, ids = (a[~land] for a in (xy, heading, speed, dest, ids))
    if resume == "past_cpa":
        assert n_lost > 0           # remembered intruders went missing
    assert n_conf > 100
    if resume != "no_conflict" and variant == "continuous":
        assert n_hold > 10          # the resume rule held some headings


def test_nearest_is_the_least_hypot_among_near_ties():
    """Intruders found in index order at 500 m, 500 (1 - 1e-11) m (the nearest, found
    second) and 500 (1 + 1e-13) m: the kernel takes the hypot of every candidate whose squared
    range could be the least, so it names the second; a far intruder is not the nearest."""
    _, fast = cases("past_cpa")
    r = 500.0
    xy = np.array([[0.0, 0.0], [r, 0.0], [0.0, r * (1 - 1e-11)], [-r * (1 + 1e-13), 0.0],
                   [900.0, 0.0]])
    heading = np.array([0.0, np.pi, 1.0, 2.0, 3.0])
    one = fast.airspace_step(xy, heading, np.full(5, 50.0), RANGE, NMAC)
    assert one.nearest[0] == 2
    assert one.nearest[4] == 1


@pytest.mark.parametrize("resume", RESUMES)
def test_threads_share_the_ownships_and_change_no_output(resume, monkeypatch):
    """The compiled step on 2 and 3 threads' worth of ownship ranges gives every output of
    one thread byte for byte, conflicts and memory in the same order; so it does when ranges
    outgrow their slots (8: flown again on one thread) and below PARALLEL_MIN_AIRCRAFT (one
    thread). Several steps, so the memory is exercised."""
    import dac.cas.kernels_mvp as km

    rng = np.random.default_rng(8)
    before = numba.get_num_threads()
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    try:
        for n in (700, km.PARALLEL_MIN_AIRCRAFT - 1):
            xy = rng.uniform(0, 5000.0, (n, 2))
            xy[:40] = xy[40:80] + rng.normal(0, 80.0, (40, 2))
            heading = rng.uniform(0, 2 * np.pi, n)
            speed, ids, off = np.full(n, 50.0), np.arange(n) * 3 + 5, rng.uniform(-3, 3, n)
            keys, kxy = np.empty(0, dtype=np.int64), np.empty((0, 4))
            for _ in range(4):
                args = (xy, heading, speed, ids, off, RANGE, NMAC, 300.0, 60.0, 1.05, 1.0,
                        1.0, RESUMES.index(resume), 0.3, 60.0, keys, kxy)
                one = km.mvp_step(*args, 1)
                assert len(one[8]) > 50
                for threads, slots in ((2, km.CHUNK_SLOTS), (3, km.CHUNK_SLOTS), (2, 8)):
                    many = km.mvp_step(*args, threads, len(one[8]) // 4, slots)
                    for a, b in zip(one, many, strict=True):
                        assert a.shape == b.shape and a.tobytes() == b.tobytes()
                # ids increasing with the index: the kept entries come sorted by key
                assert (np.diff(one[6]) > 0).all()
                keys, kxy = one[6], one[7]
                heading = np.mod(heading + rng.normal(0, 0.05, n), 2 * np.pi)
                xy = xy + 50.0 * np.column_stack([np.cos(heading), np.sin(heading)])
            if resume == "past_cpa":
                assert keys.size > 50
    finally:
        numba.set_num_threads(before)


AIRSPACE = ["sim=airspace", "cas=mvp", "rate=60", "sim.duration_s=150", "sim.n_initial=300",
            "sim.square_m=6000"]


def test_airspace_run_compiled_mvp_lock_step():
    """Lock-step: the reference run's state fed to the compiled step at every step: same
    advisories, turn rates within RATE_TOL, same past_cpa memory. (Two free continuous runs
    drift apart from those ~1e-12 differences in this dense airspace: see the quantised run.)"""
    over = AIRSPACE
    cfg = compose([*over, "backend=numpy"])
    ref_cas = mvp_cas(cfg)
    seen = {}

    class Spy:
        name = "mvp"

        def command(self, obs):
            seen["out"] = ref_cas.command(obs)
            return seen["out"]

    ref = Airspace(cfg, Spy())
    fast = mvp_cas(compose([*over, "backend=numba"]))
    rng_, nmac = float(cfg.sim.sensing_range), float(cfg.sim.nmac_radius)
    alerts = held = 0
    while ref.t < ref.n_steps:
        ref._take_off()
        speed = np.full(ref.n, ref.speed)
        one = fast.airspace_step(ref.xy, ref.heading, speed, rng_, nmac, ids=ref.ids,
                                 dest=ref.dest)
        ref.step()
        adv, rate = seen["out"]
        np.testing.assert_array_equal(one.advisory, adv)
        ok = ~np.isnan(rate)
        np.testing.assert_array_equal(np.isnan(one.turn_rate), ~ok)
        assert np.abs(one.turn_rate[ok] - rate[ok]).max(initial=0.0) <= RATE_TOL
        assert set(fast._keys.tolist()) == set(ref_cas._keys.tolist())
        alerts += int(ok.sum())
        held += int(np.sum(rate == 0.0))
    assert alerts > 1000 and held > 50


def test_airspace_run_compiled_quantised_mvp_equals_the_reference_run():
    """The quantised variant flies the advisories' own rates, so equal advisories give equal
    headings bit for bit: the whole compiled run's metrics equal the reference run's."""
    over = [*AIRSPACE, "cas.variant=quantised"]
    ref = Airspace(compose([*over, "backend=numpy"]), mvp_cas(compose([*over, "backend=numpy"])))
    run = Airspace(compose([*over, "backend=numba"]), mvp_cas(compose([*over, "backend=numba"])))
    assert run.backend == "numba" and run.cas.backend == "numba"
    assert ref.cas.backend == "numpy"
    got, want = run.run().summary(), ref.run().summary()
    assert want["alert_frac"] > 0.05
    assert got == want


def test_numpy_backend_keeps_the_reference_path():
    ref, fast = cases("past_cpa")
    xy = np.array([[0.0, 0.0], [900.0, 0.0]])
    assert ref.airspace_step(xy, np.array([0.0, np.pi]), np.full(2, 50.0), RANGE, NMAC) is None
    one = fast.airspace_step(xy, np.array([0.0, np.pi]), np.full(2, 50.0), RANGE, NMAC)
    # head-on at 900 m, 100 m/s closing: in conflict within the 10 s look-ahead, both turn
    # to their own left (MVP's perpendicular rule for d_cpa ~ 0): positive rate both
    assert pair_set(one.conflicts) == {(0, 1), (1, 0)}
    assert (one.turn_rate > 0).all()


def test_airspace_flies_the_compiled_turn_rate():
    """The continuous variant's rates reach the headings: 20 steps of the compiled run keep
    the reference run's headings within 1e-9 rad per step flown (no time to drift)."""
    over = [*AIRSPACE, "sim.duration_s=20"]
    ref = Airspace(compose([*over, "backend=numpy"]), mvp_cas(compose([*over, "backend=numpy"])))
    run = Airspace(compose([*over, "backend=numba"]), mvp_cas(compose([*over, "backend=numba"])))
    turned = 0
    for t in range(20):
        h0 = ref.heading.copy()
        a, b = ref.step(), run.step()
        assert a == b
        np.testing.assert_array_equal(run.ids, ref.ids)
        d = np.abs(np.mod(run.heading - ref.heading + np.pi, 2 * np.pi) - np.pi)
        assert d.max(initial=0.0) <= 1e-9 * (t + 1)
        if ref.n != a.airborne:     # arrivals: the indices moved, skip the count
            continue
        k = h0.size                 # take-offs are appended after the aircraft already up
        # headings that changed by something other than a whole advisory step
        step = np.abs(np.mod(ref.heading[:k] - h0 + np.pi, 2 * np.pi) - np.pi)
        turned += int(np.sum((step > 1e-6) & (np.abs(step - np.deg2rad(10.0)) > 1e-6)))
    assert turned > 50


def test_step_version_is_checked_and_keys_the_result():
    from dac.analysis.results import result_keys
    from dac.core.config import ConfigError

    with pytest.raises(ConfigError, match="cas.step_version"):
        mvp_cas(compose(["cas=mvp", "cas.step_version=0"]))
    # results made before the compiled step (no step_version) are keyed apart
    new = compose(["sim=airspace", "cas=mvp"])
    old = compose(["sim=airspace", "cas=mvp", "~cas.step_version"])
    assert result_keys(new)["result_key"] != result_keys(old)["result_key"]


def test_compiled_advisories_equal_the_reference_bit_for_bit():
    """`kernels_mvp.advisories` against `MVP._advisories` on turns at the clip, exactly
    halfway between two advisories' rates (argmin's first of equals), zero, -0.0 and NaN,
    with every active / hold combination, both variants: the same bytes."""
    from dac.cas.kernels_mvp import advisories
    from dac.table.mdp import COC

    rng = np.random.default_rng(3)
    for variant in ("continuous", "quantised"):
        cas = cases("past_cpa", variant)[1]
        tr, dt = cas.turn_rates, cas.dt
        mid = (tr[:-1] + tr[1:]) / 2 * dt
        turn = np.concatenate([rng.uniform(-1, 1, 400), mid, tr * dt, [0.0, -0.0, np.nan],
                               cas.max_turn * dt * np.array([3, -3, 1 - 1e-3, -1 + 1e-3])])
        k = turn.size
        active, hold = rng.random(k) < 0.4, rng.random(k) < 0.5
        active[400:400 + mid.size] = active[-4:] = True   # the ties and the clip alert
        speed = np.full(k, 50.0)
        dvx = np.zeros(k)
        dvy = np.tan(turn) * speed        # arctan2(dvy, speed) gives the turn back: nudged
        for m in range(400, 400 + mid.size):   # an ulp at a time until exactly, for the ties
            for _ in range(100):
                got = np.arctan2(dvy[m], speed[m])
                if got == turn[m]:
                    break
                dvy[m] = np.nextafter(dvy[m], np.inf if got < turn[m] else -np.inf)
        rates = np.arctan2(dvy, speed) / dt
        d = np.abs(rates[:, None] - tr[None, :])
        tie = np.sort(d, axis=1)[:, 0] == np.sort(d, axis=1)[:, 1]
        assert (tie & active).sum() >= 2
        want = cas._advisories(speed, dvx, dvy, active, hold)
        got = advisories(np.arctan2(dvy, speed + dvx), active, hold, dt, cas.max_turn, tr,
                         variant == "quantised", COC)
        for a, b in zip(want, got, strict=True):
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
        assert (want[0] == COC).any() and (want[0] != COC).any()
        assert np.isnan(want[1]).any() and (want[1] == 0.0).any()


def test_id_index_finds_every_id_and_no_other():
    """`_index_of` on `_id_index` by the table (ids spanning little) and by the sorted search
    (spanning more than 16 n + 1024, shuffled): each id's index, -1 for ids absent, below the
    lowest and beyond the highest."""
    from dac.cas.kernels_mvp import _id_index, _index_of

    rng = np.random.default_rng(4)
    for ids in (np.arange(50) * 3 + 5, rng.permutation(50) * 10**7 + 11):
        index = _id_index(ids.astype(np.int64))
        assert (index[1].size > 0) == (np.ptp(ids) <= 16 * ids.size + 1024)
        for i, x in enumerate(ids):
            assert _index_of(int(x), index) == i
        for x in (ids.min() - 1, ids.max() + 1, ids.max() + 10**6, ids[3] + 1, 0):
            assert _index_of(int(x), index) == -1


def test_memory_moves_at_the_tolerance_are_decided_by_the_hypot():
    """`_moved_at_most` is hypot(ax, ay) <= tol: at the tolerance, and an ulp either side,
    where the squared test alone rounds either way."""
    from dac.cas.kernels_mvp import _moved_at_most

    rng = np.random.default_rng(5)
    tol = 75.0
    tol2 = (tol * tol * (1 - 1e-9), tol * tol * (1 + 1e-9))
    for a in rng.uniform(0, 2 * np.pi, 2000):
        for r in (tol, np.nextafter(tol, 0), np.nextafter(tol, 100), tol * 0.5, tol * 1.5):
            ax, ay = r * np.cos(a), r * np.sin(a)
            assert _moved_at_most(ax, ay, tol, tol2) == (np.hypot(ax, ay) <= tol)
