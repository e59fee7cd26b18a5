"""The one-kernel airspace step (dac.table.kernels_airspace) against the sense -> observe ->
lookup -> fuse reference: the same sensed counts and NMAC pairs, fused Q rows within 1e-9
relative (theta takes libm's atan2, the reference numpy's), the same advisories wherever
the reference's best two actions are not tied at that level."""

import numpy as np
import pytest

from dac.cas.base import TableCAS
from dac.core.config import compose
from dac.sim.airspace import Airspace
from dac.sim.traffic import observe, sense_pairs
from dac.table.kernels import q_rows
from dac.table.mdp import COC
from dac.table.vi import QTable

pytest.importorskip("numba")

RANGE, NMAC = 1000.0, 150.0


def reference(table, fusion, xy, heading, speed):
    """(counts, close pairs by i then j, has, fused Q rows, advisory) the slow way."""
    pairs = sense_pairs(xy, RANGE)
    obs = observe(xy, heading, speed, xy, pairs, backend="numpy")
    ref = TableCAS("ref", QTable(table.grid, table.model, table.q, backend="numpy"), fusion)
    has, q = ref.fused_q(obs)
    d = xy[pairs[:, 1]] - xy[pairs[:, 0]]
    close = pairs[np.hypot(d[:, 0], d[:, 1]) < NMAC]
    close = close[np.lexsort((close[:, 1], close[:, 0]))]
    return obs.counts, close, has, q, ref.advise(obs)


def not_tied(q, rel=1e-9):
    top = np.sort(q, axis=1)
    return top[:, -1] - top[:, -2] > rel * np.maximum(1.0, np.abs(top[:, -1]))


def test_interp3_is_bitwise_q_rows(small_table):
    # states on nodes (fraction 0), between, clamped beyond either end of rho, wrapped angles
    from dac.table.kernels_airspace import _interp3

    probe = np.array([[0.0, 0.0, 0.0, 50.0, 50.0]])
    grid, q = small_table._speed_slice(probe)
    axes = small_table._axes(grid)
    rng = np.random.default_rng(3)
    s = np.column_stack([rng.uniform(-20, 1.1 * grid.axes[0].hi, 3000),
                         rng.uniform(-1, 7.5, 3000), rng.uniform(-1, 7.5, 3000)])
    s[:500, 0] = np.round(s[:500, 0] / grid.axes[0].spacing) * grid.axes[0].spacing
    s[500:1000, 1] = np.round(s[500:1000, 1] / grid.axes[1].spacing) * grid.axes[1].spacing
    s[1000:1200, 2] = 0.0
    want = q_rows(s, q, *axes, np.inf, np.zeros(6))
    got = np.array([_interp3.py_func(q, *row, *axes) for row in s])
    assert got.tobytes() == want.tobytes()


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
@pytest.mark.parametrize("speeds", ["node", "random"])
def test_one_kernel_step_matches_the_reference(small_table, fusion, speeds):
    rng = np.random.default_rng(4)
    n = 600
    for _ in range(3):
        xy = rng.uniform(0, 6000.0, (n, 2))
        xy[:20] = xy[20:40] + rng.normal(0, 60.0, (20, 2))   # some NMAC pairs
        heading = rng.uniform(0, 2 * np.pi, n)
        speed = np.full(n, 50.0) if speeds == "node" else rng.uniform(40.0, 60.0, n)
        counts, close, fused, adv, nearest = small_table.airspace_advice(
            xy, heading, speed, RANGE, NMAC, fusion)
        r_counts, r_close, has, q, r_adv = reference(small_table, fusion, xy, heading, speed)
        np.testing.assert_array_equal(counts, r_counts)
        # each aircraft's nearest sensed intruder, brute force (random positions: no ties)
        d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        d[d > RANGE] = np.inf
        np.testing.assert_array_equal(nearest, np.where(np.isfinite(d.min(1)), d.argmin(1), -1))
        np.testing.assert_array_equal(close, r_close)
        assert close.shape[0] >= 10
        scale = np.maximum(1.0, np.abs(q).max(axis=1, keepdims=True))
        assert (np.abs(fused[has] - q) <= 1e-9 * scale).all()
        assert (adv[~has] == COC).all() and (fused[~has] == 0).all()
        ok = np.flatnonzero(has)[not_tied(q)]
        assert ok.size > 0.9 * has.sum()
        np.testing.assert_array_equal(adv[ok], r_adv[ok])


def test_airspace_one_kernel_against_the_reference_run(small_table):
    """Lock-step: the reference run's state fed to the one-kernel step at every step; the
    same advisories (up to ties), then both whole runs give the same metrics."""
    cfg = compose(["mdp=small", "rate=60", "sim.duration_s=150", "sim.n_initial=300",
                   "sim.square_m=6000", "backend=numpy"])
    ref = Airspace(cfg, TableCAS("vicas_multi",
                                 QTable(small_table.grid, small_table.model, small_table.q,
                                        backend="numpy"), "min"))
    fast = TableCAS("vicas_multi", small_table, "min")
    compared = alerts = 0
    while ref.t < ref.n_steps:
        ref._take_off()
        speed = np.full(ref.n, ref.speed)
        one = fast.airspace_step(ref.xy, ref.heading, speed, RANGE, NMAC)
        counts, adv = one.counts, one.advisory
        r_counts, _, has, q, r_adv = reference(small_table, "min", ref.xy, ref.heading, speed)
        np.testing.assert_array_equal(counts, r_counts)
        ok = np.flatnonzero(has)[not_tied(q)]
        np.testing.assert_array_equal(adv[ok], r_adv[ok])
        compared += ok.size
        alerts += ref.step().alerts
    assert compared > 1000 and alerts > 100
    one = Airspace(compose(["mdp=small", "rate=60", "sim.duration_s=150", "sim.n_initial=300",
                            "sim.square_m=6000"]), fast).run()
    assert one.backend == "numba"
    assert one.summary() == ref.summary()
    # on one thread (the default run above shares its 300+ ownships among numba's threads)
    import numba

    before = numba.get_num_threads()
    single = Airspace(compose(["mdp=small", "rate=60", "sim.duration_s=150",
                               "sim.n_initial=300", "sim.square_m=6000", "sim.threads=1"]),
                      fast).run()
    assert single.threads == 1 and numba.get_num_threads() == before
    assert single.summary() == ref.summary()


def dense_airspace(rng, n=900, side=4000.0):
    """Random aircraft in a square crowded enough that each senses ~40 intruders."""
    xy = rng.uniform(0, side, (n, 2))
    xy[:30] = xy[30:60] + rng.normal(0, 40.0, (30, 2))
    return xy, rng.uniform(0, 2 * np.pi, n), np.full(n, 50.0)


def test_min_fusion_skips_rows_and_gives_the_unskipped_result_bit_for_bit(small_table):
    """The min fusion skips intruders whose cell floor lies above the fused row: the same
    counts, NMAC pairs, fused rows (bytes), advisories and nearest intruders as the kernel
    that interpolates every row, with far fewer rows interpolated. The closest fusion
    interpolates one row per ownship, the sum every one."""
    rng = np.random.default_rng(11)
    for _ in range(3):
        xy, heading, speed = dense_airspace(rng)
        full = small_table.airspace_advice(xy, heading, speed, RANGE, NMAC, "min", skip=False,
                                           with_rows=True)
        fast = small_table.airspace_advice(xy, heading, speed, RANGE, NMAC, "min",
                                           with_rows=True)
        counts, rows = full[0], full[5]
        assert counts.mean() > 20
        np.testing.assert_array_equal(rows, counts)
        for a, b in zip(full[:5], fast[:5], strict=True):
            assert a.tobytes() == b.tobytes()
        assert fast[5].sum() < 0.6 * counts.sum()
        assert (fast[5] >= (counts > 0)).all()
        closest = small_table.airspace_advice(xy, heading, speed, RANGE, NMAC, "closest",
                                              with_rows=True)
        np.testing.assert_array_equal(closest[5], counts > 0)
        assert small_table.airspace_advice(xy, heading, speed, RANGE, NMAC, "sum",
                                           with_rows=True)[5].sum() == counts.sum()


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
def test_threads_share_the_ownships_and_change_no_output(small_table, fusion):
    """The ownships shared among threads in 8 ranges a thread (16, 24 with 2, 3) give every
    output byte for byte as one thread visiting them all; so does an airspace below
    PARALLEL_MIN_AIRCRAFT, which stays on one thread."""
    import numba

    from dac.table.kernels_airspace import PARALLEL_MIN_AIRCRAFT

    rng = np.random.default_rng(12)
    before = numba.get_num_threads()
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    try:
        for n in (900, 1001, PARALLEL_MIN_AIRCRAFT - 1):
            xy, heading, speed = dense_airspace(rng, n=n)
            one = small_table.airspace_advice(xy, heading, speed, RANGE, NMAC, fusion,
                                              with_rows=True, threads=1)
            assert one[0].sum() > 10 * n and one[1].shape[0] > 0
            for threads in (2, 3):
                many = small_table.airspace_advice(xy, heading, speed, RANGE, NMAC, fusion,
                                                   with_rows=True, threads=threads)
                for a, b in zip(one, many, strict=True):
                    assert a.shape == b.shape and a.tobytes() == b.tobytes()
    finally:
        numba.set_num_threads(before)


def test_row_floors_bound_every_interpolated_row_of_their_cell(small_table):
    """Brute force: at random (rho, theta, psi), snapped onto nodes or between them, the
    floor of the cell `_floor_cell` picks lies below every action's interpolated value
    (floor3), and floor2 below floor3; each floor is the least corner value of its cell,
    so some state of the cell (a corner) attains it."""
    from dac.table.kernels_airspace import _floor_cell, row_floors

    probe = np.array([[0.0, 0.0, 0.0, 50.0, 50.0]])
    grid, q = small_table._speed_slice(probe)
    axes = small_table._axes(grid)
    lo, hi, sp, nn, per, strides = axes
    floor2, floor3 = row_floors(q, nn, strides)
    rng = np.random.default_rng(5)
    s = np.column_stack([rng.uniform(0, hi[0], 4000), rng.uniform(0, 2 * np.pi, 4000),
                         rng.uniform(0, 2 * np.pi, 4000)])
    for a in range(3):   # some coordinates a hair off a node: snapped up or down
        k = rng.integers(0, nn[a], 600)
        s[600 * a:600 * (a + 1), a] = np.minimum(k * sp[a] + rng.choice([-1e-12, 1e-12], 600),
                                                 hi[a] - 1e-12)
    s[3500:, 1:] = 2 * np.pi - 1e-13   # angles just below 2 pi: node 0 after snapping
    rows = q_rows(s, q, *axes, np.inf, np.zeros(6))
    cell = np.array([[_floor_cell.py_func(v, lo[a], sp[a], nn[a], per[a])
                      for a, v in enumerate(state)] for state in s])
    f3 = floor3[cell[:, 0], cell[:, 1], cell[:, 2]]
    f2 = floor2[cell[:, 0], cell[:, 2]]
    assert (rows.min(axis=1) >= f3).all()
    assert (f3 >= f2).all()
    # the floor of a cell is attained at one of its corners
    corner = q.reshape(nn[0], nn[1], nn[2], 6).min(axis=3)
    i, j, k = 3, nn[1] - 1, 2
    assert floor3[i, j, k] == min(corner[a, b, c] for a in (i, i + 1) for b in (j, 0)
                                  for c in (k, k + 1))


def test_range_and_nmac_tests_at_their_boundaries_follow_the_hypot(small_table):
    """The scan decides on squared offsets and takes the hypot only within rounding of the
    sensing range or the NMAC radius: intruders exactly at, an ulp inside and an ulp outside
    each radius, along the axes and the diagonals, are sensed and paired exactly as
    `math.hypot` says (brute force), and the nearest lies at the least hypot."""
    import math

    pts = [(0.0, 0.0)]
    for r in (RANGE, NMAC):
        for v in (r, np.nextafter(r, 0.0), np.nextafter(r, np.inf)):
            for ax, ay in ((1.0, 0.0), (0.0, -1.0), (math.sqrt(0.5), math.sqrt(0.5)),
                           (-0.6, 0.8)):
                pts.append((v * ax, v * ay))
    # spread out so that only the ownship at the origin senses them all
    xy = np.array(pts)
    n = len(xy)
    heading = np.zeros(n)
    counts, close, fused, adv, nearest = small_table.airspace_advice(
        xy, heading, np.full(n, 50.0), RANGE, NMAC, "min")
    d = np.array([[math.hypot(*(xy[j] - xy[i])) for j in range(n)] for i in range(n)])
    np.fill_diagonal(d, np.inf)
    np.testing.assert_array_equal(counts, (d <= RANGE).sum(axis=1))
    want = sorted((i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] < NMAC)
    assert [tuple(p) for p in close] == want
    assert counts[0] < n - 1 and (d[0] < NMAC).sum() < 12      # some fall outside each test
    # the nearest is at the least hypot (these points tie: any of the tied is the first found)
    d[d > RANGE] = np.inf
    assert (nearest >= 0).all()
    np.testing.assert_array_equal(d[np.arange(n), nearest], d.min(axis=1))
