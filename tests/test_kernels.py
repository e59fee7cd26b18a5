"""The compiled kernels (dac.table.kernels) against the plain numpy reference path.

Both backends must give the same Q rows up to float rounding, the same advisories wherever
the reference's best two actions are not tied (gap above 1e-9 of the row's scale), and the
same sparse transition.
"""

import numpy as np
import pytest

from dac.cas.base import TableCAS, closest_rows
from dac.core.config import ConfigError, compose
from dac.sim.airspace import Airspace
from dac.sim.traffic import observe, sense_pairs
from dac.table.grid import Grid
from dac.table.mdp import COC, PairwiseModel
from dac.table.vi import QTable, build_transition, check_backend, value_iteration

pytest.importorskip("numba")

# a grid with every axis live (speed axes of 3 nodes) and a table of random values: no ties
SPEED_GRID = ["mdp.grid.rho.n=9", "mdp.grid.theta.n=8", "mdp.grid.psi.n=7",
              "mdp.grid.v_own.n=3", "mdp.grid.v_int.n=3"]


def random_table(cfg, backend, seed=0):
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    q = np.random.default_rng(seed).normal(size=(grid.n_states, 6))
    return QTable(grid, model, q, backend=backend)


def random_states(rng, m, rho_max, speeds=(40.0, 60.0)):
    """States on and off the grid: ranges beyond rho_max, angles outside [0, 2pi), nodes."""
    s = np.column_stack([
        rng.uniform(-50.0, 1.2 * rho_max, m), rng.uniform(-7.0, 13.0, m),
        rng.uniform(-7.0, 13.0, m), rng.uniform(speeds[0] - 5, speeds[1] + 5, m),
        rng.uniform(*speeds, m)])
    s[: m // 4, 0] = np.round(s[: m // 4, 0] / 225.0) * 225.0          # rho on nodes
    s[m // 4: m // 2, 1] = np.round(s[m // 4: m // 2, 1] / (np.pi / 4)) * (np.pi / 4)
    s[: m // 8, 3:] = 50.0                                            # speeds on a node
    return s


def not_tied(q, rel=1e-9):
    top = np.sort(q, axis=1)
    return top[:, -1] - top[:, -2] > rel * np.maximum(1.0, np.abs(top[:, -1]))


@pytest.mark.parametrize("overrides", [SPEED_GRID, ["mdp=small"]])
def test_q_rows_match_reference(overrides):
    cfg = compose(overrides)
    fast, ref = random_table(cfg, "numba"), random_table(cfg, "numpy")
    rng = np.random.default_rng(1)
    states = random_states(rng, 4000, fast.grid.rho_max)
    np.testing.assert_allclose(fast.q_values(states), ref.q_values(states), rtol=0, atol=1e-12)
    # every state on one speed node: the 3-axis sub-table path of both backends
    same = states.copy()
    same[:, 3:] = 50.0
    np.testing.assert_allclose(fast.q_values(same), ref.q_values(same), rtol=0, atol=1e-12)
    assert (fast.q_values(same[same[:, 0] > fast.grid.rho_max]) == fast.q_terminal).all()


def random_obs(rng, n, square, speeds):
    xy = rng.uniform(0, square, size=(n, 2))
    heading = rng.uniform(0, 2 * np.pi, n)
    i, j = np.triu_indices(n, 1)
    return observe(xy, heading, speeds, rng.uniform(0, square, size=(n, 2)),
                   np.stack([i, j], 1), sensing_range=1000.0)


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
@pytest.mark.parametrize("speeds", ["node", "random"])
def test_fused_advice_matches_reference(fusion, speeds):
    cfg = compose(SPEED_GRID)
    fast = TableCAS("x", random_table(cfg, "numba"), fusion)
    ref = TableCAS("x", random_table(cfg, "numpy"), fusion)
    rng = np.random.default_rng(2)
    for _ in range(20):
        n = 60
        v = np.full(n, 50.0) if speeds == "node" else rng.uniform(40.0, 60.0, n)
        obs = random_obs(rng, n, 3000.0, v)
        has, q = ref.fused_q(obs)
        fused, adv = fast.table.fused_advice(obs.states, obs.starts, obs.counts, fusion)
        np.testing.assert_allclose(fused[has], q, rtol=0, atol=1e-12)
        assert (adv[~has] == COC).all()
        ok = np.zeros(n, bool)
        ok[np.flatnonzero(has)[not_tied(q)]] = True
        assert ok.sum() > 0.9 * has.sum()
        np.testing.assert_array_equal(fast.advise(obs)[ok], ref.advise(obs)[ok])
        np.testing.assert_array_equal(fast.advise(obs)[~has], ref.advise(obs)[~has])


def test_closest_picks_the_nearest_intruder_by_hand():
    cfg = compose(SPEED_GRID)
    table = random_table(cfg, "numba")
    # aircraft 0 senses intruders at 700 m, 300 m and 300 m: the first 300 m row is used
    states = np.array([[700.0, 1.0, 2.0, 50.0, 50.0], [300.0, 0.3, 4.0, 50.0, 50.0],
                       [300.0, 5.0, 1.0, 50.0, 50.0]])
    fused, adv = table.fused_advice(states, np.array([0, 3]), np.array([3, 0]), "closest")
    expect = table.q_values(states[1:2])[0]
    np.testing.assert_allclose(fused[0], expect, atol=1e-15)
    assert adv[0] == int(np.argmax(expect)) and adv[1] == COC


def test_airspace_runs_identical_on_both_backends(small_table):
    """Lock-step airspace runs (dense traffic, solved small table): the same advisory of
    every aircraft at every step, so the same trajectories."""
    cfg = compose(["mdp=small", "rate=60", "sim.duration_s=150", "sim.n_initial=300",
                   "sim.square_m=6000"])
    runs = {}
    for backend in ("numba", "numpy"):
        table = QTable(small_table.grid, small_table.model, small_table.q, backend=backend)
        runs[backend] = Airspace(cfg, TableCAS("vicas_multi", table, "min"))
    a, b = runs["numba"], runs["numpy"]
    alerts = 0
    while a.t < a.n_steps:
        ia, ib = a.step(), b.step()
        assert ia == ib
        np.testing.assert_array_equal(a.heading, b.heading)
        alerts += ia.alerts
    assert alerts > 100  # the table did steer
    assert a.summary() == b.summary()


@pytest.mark.parametrize("overrides", [["mdp=small"], SPEED_GRID])
def test_transition_build_matches_reference(overrides):
    cfg = compose(overrides)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    fast = build_transition(grid, model, 1000, progress=False, backend="numba", threads=2)
    ref = build_transition(grid, model, 1000, progress=False, backend="numpy")
    ref.sort_indices()
    np.testing.assert_array_equal(fast.indptr, ref.indptr)
    np.testing.assert_array_equal(fast.indices, ref.indices)
    np.testing.assert_allclose(fast.data, ref.data, rtol=0, atol=1e-14)
    # rows are sub-stochastic: the missing mass went to the terminal state
    assert fast.sum(axis=1).max() <= 1.0 + 1e-12


@pytest.mark.parametrize("threads", [1, 3])
def test_fused_sweeps_give_the_reference_q_bit_for_bit(threads):
    """value_iteration's compiled sweep (one pass over T, states split over `threads`) against
    scipy's product and numpy's reductions: the same Q bits, residuals and sweep count."""
    cfg = compose(["mdp=small"])
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    T = build_transition(grid, model, 1000, progress=False)
    R = model.reward(grid.states()).T.copy()
    tol = float(cfg.mdp.solver.tolerance)
    ref_q, ref = value_iteration(T, R, model.discount, tol, 500, False, 1, backend="numpy")
    q, stats = value_iteration(T, R, model.discount, tol, 500, False, threads, backend="numba")
    assert ref.sweeps > 20 and ref.residual < tol   # converged, after real work
    assert stats.sweeps == ref.sweeps
    assert stats.residuals == ref.residuals
    np.testing.assert_array_equal(q, ref_q)
    # a cap on the sweeps stops both at the same, unconverged Q
    q5, s5 = value_iteration(T, R, model.discount, tol, 5, False, threads, backend="numba")
    r5, _ = value_iteration(T, R, model.discount, tol, 5, False, 1, backend="numpy")
    assert s5.sweeps == 5 and s5.residual > tol
    np.testing.assert_array_equal(q5, r5)


def test_bad_backend_names_the_key():
    with pytest.raises(ConfigError, match="backend='cuda'.*numba, numpy"):
        check_backend("cuda")


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
def test_ties_go_to_the_lowest_action_like_argmax(fusion):
    """A table whose rows tie between WR and WL (and a constant one): np.argmax's rule."""
    cfg = compose(SPEED_GRID)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    q = np.tile([0.0, 2.0, 1.0, 2.0, 0.0, -1.0], (grid.n_states, 1))
    states = np.array([[500.0, 1.0, 2.0, 45.0, 55.0], [900.0, 3.0, 0.5, 50.0, 50.0]])
    for table_q, expect in ((q, 1), (np.zeros_like(q), 0)):
        fast = QTable(grid, model, table_q, backend="numba")
        _, adv = fast.fused_advice(states, np.array([0]), np.array([2]), fusion)
        ref = QTable(grid, model, table_q, backend="numpy")
        assert adv[0] == expect == int(np.argmax(ref.q_values(states[:1])[0]))


# --- the compiled observe (dac.table.kernels.pair_states / pair_theta) against the numpy path ---

OBS_FIELDS = ("own", "intruder", "states", "counts", "starts")


def assert_same_bits(fast, ref):
    """Every pair array of two Observations identical: dtype, shape and every byte (so +0.0
    and -0.0 differ, which np.array_equal alone would let through)."""
    for name in OBS_FIELDS:
        a, b = getattr(fast, name), getattr(ref, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert np.array_equal(a, b), name
        assert a.tobytes() == b.tobytes(), name


def observe_both(*args, **kw):
    fast = observe(*args, backend="numba", **kw)
    ref = observe(*args, backend="numpy", **kw)
    assert_same_bits(fast, ref)
    return ref


def edge_airspace(rng, n, square):
    """Positions with duplicates and signed zeros, headings at and near 0, +/-pi and 2pi."""
    xy = rng.uniform(0.0, square, size=(n, 2))
    heading = rng.uniform(0.0, 2 * np.pi, n)
    if n >= 8:
        xy[1] = xy[0]                                   # the same position: rho 0
        xy[3] = xy[2] + [-1e-9, 0.0]                    # bearing exactly pi
        xy[5] = xy[4] + [-50.0, 1e-300]                 # bearing just below pi
        xy[6] = [0.0, 0.0]
        xy[7] = [3.0, -0.0]                             # bearing -0.0 from aircraft 6
        edges = [0.0, 1e-17, np.pi, -np.pi, np.nextafter(np.pi, 0), np.nextafter(np.pi, 4),
                 2 * np.pi - 1e-16, np.nextafter(2 * np.pi, 0), -1e-17, 7.0, -4.0]
        k = min(len(edges), n)
        heading[:k] = edges[:k]
        heading[n // 2:n // 2 + 3] = heading[0]        # equal headings: psi 0
        heading[6] = 0.0                                # theta -0.0 - 0.0 towards 7
    return xy, heading


@pytest.mark.parametrize("n", [0, 1, 2, 3, 9, 60, 400])
@pytest.mark.parametrize("both", [True, False])
def test_compiled_observe_is_bitwise_the_reference(n, both):
    rng = np.random.default_rng(n)
    speeds = rng.choice([40.0, 50.0, 60.0], n)
    dest = rng.uniform(0, 3000, size=(n, 2))
    for trial in range(4):
        xy, heading = edge_airspace(rng, n, 3000.0 if trial else 300.0)
        # pairs of the k-d tree, every candidate pair filtered by range, none, one, repeats
        i, j = np.triu_indices(n, 1)
        every = np.stack([i, j], 1)
        candidates = [sense_pairs(xy, 1000.0), every, np.empty((0, 2), np.int64), every[:1],
                      np.concatenate([every, every[::-1], every[:5]])]
        for pairs in candidates:
            obs = observe_both(xy, heading, speeds, dest, pairs, both_directions=both)
            observe_both(xy, heading, speeds, dest, pairs, sensing_range=700.0,
                         both_directions=both)
            assert obs.own.shape[0] == (2 if both else 1) * len(pairs)


def test_compiled_observe_on_recorded_dense_airspace(small_table):
    """Every step of a dense airspace (1,000+ aircraft, tens of thousands of pairs)."""
    cfg = compose(["mdp=small", "rate=60", "sim.duration_s=40", "sim.n_initial=1500",
                   "sim.square_m=8000", "backend=numpy"])
    sim = Airspace(cfg, TableCAS("vicas_multi", small_table, "min"))
    most = 0
    while sim.t < sim.n_steps:
        sim.step()
        speed = np.full(sim.n, sim.speed)
        pairs = sense_pairs(sim.xy, sim.sensing_range)
        obs = observe_both(sim.xy, sim.heading, speed, sim.dest, pairs,
                           prev_dist=sim.prev_dist, ids=sim.ids)
        most = max(most, obs.own.shape[0])
    assert most > 20_000


def test_airspace_lock_step_observe_backends(small_table, monkeypatch):
    """The same table lookups, `observe` compiled in one run and numpy in the other: the
    same observations and every advisory of every step equal."""
    import dac.sim.airspace as airspace

    seen = []

    def spy(*args, **kw):
        seen.append(kw.get("backend"))
        return observe(*args, **kw)

    monkeypatch.setattr(airspace, "observe", spy)
    cfg = {b: compose(["mdp=small", "rate=60", "sim.duration_s=120", "sim.n_initial=300",
                       "sim.square_m=6000", f"backend={b}"]) for b in ("numba", "numpy")}

    class Recording(TableCAS):
        airspace_step = None   # the sense/observe/advise path (not the one-kernel step)

        def advise(self, obs):
            adv = super().advise(obs)
            self.log.append((obs, adv))
            return adv

    runs = {}
    for b in ("numba", "numpy"):
        cas = Recording("vicas_multi", small_table, "min")
        cas.log = []
        runs[b] = Airspace(cfg[b], cas)
    a, b = runs["numba"], runs["numpy"]
    assert (a.backend, b.backend) == ("numba", "numpy")
    alerts = 0
    while a.t < a.n_steps:
        ia, ib = a.step(), b.step()
        assert seen[-2:] == ["numba", "numpy"]
        (obs_a, adv_a), (obs_b, adv_b) = a.cas.log[-1], b.cas.log[-1]
        assert_same_bits(obs_a, obs_b)
        np.testing.assert_array_equal(adv_a, adv_b)
        assert ia == ib
        assert a.xy.tobytes() == b.xy.tobytes() and a.heading.tobytes() == b.heading.tobytes()
        alerts += ia.alerts
    assert alerts > 100
    assert a.summary() == b.summary()


def test_stress_episodes_same_on_both_observe_backends(small_table, monkeypatch):
    """The stress experiment's batched episodes (`EpisodeBatch`): every metric equal."""
    import dac.sim.episodes as episodes
    from dac.sim.stress import run_n

    seen = set()

    def spy(*args, **kw):
        seen.add(kw.get("backend"))
        return observe(*args, **kw)

    monkeypatch.setattr(episodes, "observe", spy)
    rows = []
    for b in ("numba", "numpy"):
        cfg = compose(["mdp=small", "sim=stress", "sim.episodes=200", f"backend={b}"])
        row = run_n(cfg, TableCAS("vicas_multi", small_table, "min"), 6)
        row.pop("wall_s")
        rows.append(row)
    assert seen == {"numba", "numpy"}
    assert rows[0] == rows[1]
    assert rows[0]["p_nmac"] < 1.0


# --- cas.q_dtype=float32: the table stored in float32 for the lookups ---
#
# The rounding bound. Storing q in float32 rounds each value to nearest: |fl32(q) - q| <=
# 2^-24 |q| (q is far inside float32's normal range). Both lookups use the same float64
# weights w_j >= 0 (sum 1) and float64 sums, so a looked-up Q(s, a) moves by at most
# E(s, a) = 2^-24 sum_j w_j |q_ja|, the lookup of the table |Q| scaled by 2^-24 (plus the
# float64 rounding of the two sums of <= 32 terms, below 2^-45 of the same sum: the cushion
# in U32). A min over intruders moves by at most the max of their E, a sum by the sum of
# their E, the closest fusion by its one pair's E. So where the float64 argmax a and the
# float32 argmax b differ, Q64(a) - Q64(b) <= E(a) + E(b): the advisories agree wherever the
# float64 top-2 gap exceeds 2 max_a E(s, a) (<= 2^-23 max |q| over the state's vertices).

U32 = 2.0 ** -24 + 2.0 ** -45


def near_tie_table(cfg, seed=0):
    """Random Q over many magnitudes; at the vertices of theta < pi (a region, so that the
    states inside it have near ties on every corner) actions 1 and 3 are the top two, within
    float32 rounding of each other (so float32 flips some advisories); at every 7th vertex
    exactly tied."""
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    rng = np.random.default_rng(seed)
    n = grid.n_states
    q = rng.normal(size=(n, 6)) * 10.0 ** rng.uniform(-3, 3, (n, 1))
    near = grid.states()[:, 1] < np.pi
    top = np.abs(q).max(axis=1) + q[:, 1]
    q[near, 1] = top[near]
    q[near, 3] = top[near] * (1.0 + rng.uniform(-3e-8, 3e-8, near.sum()))
    q[::7, 3] = q[::7, 1]
    return grid, model, q


def fused_bound(abs_rows, obs, fusion):
    """E of each aircraft's fused row from the per-pair E rows (see above)."""
    has = obs.counts > 0
    out = np.zeros((obs.n, 6))
    if fusion == "closest":
        _, rows = closest_rows(obs)
        out[has] = abs_rows[rows]
    else:
        ufunc = np.maximum if fusion == "min" else np.add
        out[has] = ufunc.reduceat(abs_rows, obs.starts[has], axis=0)
    return out


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
@pytest.mark.parametrize("speeds", ["node", "random"])
def test_float32_q_agrees_with_float64_except_within_the_rounding_bound(fusion, speeds):
    cfg = compose(SPEED_GRID)
    grid, model, q = near_tie_table(cfg)
    t64 = QTable(grid, model, q, backend="numba")
    t32 = QTable(grid, model, q, backend="numba", q_dtype="float32")
    tabs = QTable(grid, model, np.abs(q), backend="numpy")    # the bound, by the reference
    assert t64.q is q and t32.q.dtype == np.float32 and t32.q.nbytes * 2 == q.nbytes
    rng = np.random.default_rng(3)
    differ = safe_total = aircraft = 0
    for _ in range(30):
        n = 80
        v = np.full(n, 50.0) if speeds == "node" else rng.uniform(40.0, 60.0, n)
        obs = random_obs(rng, n, 2500.0, v)
        if speeds == "node":   # the speed sub-table path: it is float32 too
            assert t32._speed_slice(obs.states)[1].dtype == np.float32
        f64, a64 = t64.fused_advice(obs.states, obs.starts, obs.counts, fusion)
        f32, a32 = t32.fused_advice(obs.states, obs.starts, obs.counts, fusion)
        e = fused_bound(U32 * tabs.q_values(obs.states), obs, fusion)
        has = obs.counts > 0
        assert (np.abs(f32 - f64) <= e).all()
        assert (f32 != f64)[has].any()                  # the float32 table is what was read
        top = np.sort(f64, axis=1)
        safe = has & (top[:, -1] - top[:, -2] > 2 * e.max(axis=1))
        np.testing.assert_array_equal(a32[safe], a64[safe])
        d = np.flatnonzero(a32 != a64)
        gap = f64[d, a64[d]] - f64[d, a32[d]]
        assert (gap <= e[d, a64[d]] + e[d, a32[d]]).all()
        assert (a64[~has] == COC).all() and (a32[~has] == COC).all()
        # the rows-only lookup (numba) and the numpy reference path read float32 alike
        r64, r32 = t64.q_values(obs.states), t32.q_values(obs.states)
        e_rows = U32 * tabs.q_values(obs.states)
        assert (np.abs(r32 - r64) <= e_rows).all()
        ref32 = QTable(grid, model, q, backend="numpy", q_dtype="float32")
        np.testing.assert_allclose(ref32.q_values(obs.states), r32, rtol=0, atol=1e-12)
        differ += d.size
        safe_total += int(safe.sum())
        aircraft += int(has.sum())
    assert differ > 0                      # the near ties did flip: the bound was exercised
    assert safe_total > 0.3 * aircraft     # and most advisories were held to agree


def test_float32_q_on_the_solved_table_changes_no_advisory(small_table):
    """The solved small table (no planted ties), random airspace states: no advisory moves."""
    t32 = QTable(small_table.grid, small_table.model, small_table.q, q_dtype="float32")
    rng = np.random.default_rng(4)
    for fusion in TableCAS.FUSIONS:
        obs = random_obs(rng, 300, 4000.0, np.full(300, 50.0))
        _, a64 = small_table.fused_advice(obs.states, obs.starts, obs.counts, fusion)
        _, a32 = t32.fused_advice(obs.states, obs.starts, obs.counts, fusion)
        np.testing.assert_array_equal(a32, a64)


def test_bad_q_dtype_names_the_key_and_the_choices():
    from dac.cli.checks import validate
    from dac.table.vi import check_q_dtype

    with pytest.raises(ConfigError, match=r"cas\.q_dtype='float16': must be one of float64, "
                                          r"float32"):
        validate(compose(["cas.q_dtype=float16"]))
    with pytest.raises(ConfigError, match=r"cas\.q_dtype='half'"):
        check_q_dtype("half")
    cfg = compose(SPEED_GRID)
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    with pytest.raises(ConfigError, match=r"cas\.q_dtype"):
        QTable(grid, model, np.zeros((grid.n_states, 6)), q_dtype="float16")
    for name in ("vicas_multi", "vicas_closest", "vicas_sum"):
        validate(compose([f"cas={name}", "cas.q_dtype=float32"]))


@pytest.mark.parametrize("linux_mapping", [True, False])
def test_mapped_empty_gives_a_writable_array_of_its_own(monkeypatch, linux_mapping):
    """`vi.mapped_empty` (the transition's arrays): the asked size and dtype, writable, its
    memory its own (two arrays do not alias), in a mapping and without one (np.empty)."""
    import mmap

    from dac.table import vi

    if not linux_mapping:
        monkeypatch.delattr(mmap, "MAP_ANONYMOUS", raising=False)
    elif not hasattr(mmap, "MAP_ANONYMOUS"):
        pytest.skip("no anonymous mappings on this platform")
    a = vi.mapped_empty(1000, np.int32)
    b = vi.mapped_empty(1000, np.int32)
    assert a.shape == (1000,) and a.dtype == np.int32 and a.flags.writeable
    a[:] = np.arange(1000)
    b[:] = -1
    np.testing.assert_array_equal(a, np.arange(1000))
    assert isinstance(getattr(a.base, "obj", None), mmap.mmap) == linux_mapping
    assert vi.mapped_empty(0, np.float64).shape == (0,)
