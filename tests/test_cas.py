"""The CAS: fusion over intruders, registry, and the table seen through the simulator."""

import numpy as np
import pytest

from dac.cas.base import NoCAS, TableCAS, cas_factory, make_cas
from dac.core.config import ConfigError, compose, group_options
from dac.sim.traffic import observe
from dac.table.mdp import ACTION_NAMES, COC


class StubTable:
    """Q rows from a fixed random linear map of the state (any deterministic function works)."""

    def __init__(self, seed=0):
        self.w = np.random.default_rng(seed).normal(size=(5, 6))
        self.calls = 0

    def q_values(self, states):
        self.calls += 1
        s = np.asarray(states, float)
        return np.sin(s / [300.0, 1.0, 1.0, 20.0, 20.0]) @ self.w


def random_obs(rng, n=12, square=4000.0, sensing=1000.0):
    xy = rng.uniform(0, square, size=(n, 2))
    heading = rng.uniform(0, 2 * np.pi, n)
    dest = rng.uniform(0, square, size=(n, 2))
    i, j = np.triu_indices(n, 1)
    return observe(xy, heading, np.full(n, 50.0), dest, np.stack([i, j], 1),
                   sensing_range=sensing)


def reference_advice(obs, table, fusion):
    """Per-aircraft loop over its intruders: an independent statement of SPEC section 2."""
    adv = np.full(obs.n, COC)
    for a in range(obs.n):
        rows = [k for k in range(obs.own.size) if obs.own[k] == a]
        if not rows:
            continue
        q = table.q_values(obs.states[rows])
        if fusion == "min":
            fused = q.min(axis=0)
        elif fusion == "sum":
            fused = q.sum(axis=0)
        else:
            fused = q[np.argmin(obs.states[rows, 0])]
        adv[a] = int(np.argmax(fused))
    return adv


@pytest.mark.parametrize("fusion", ["min", "sum", "closest"])
def test_fusion_matches_per_aircraft_loop(fusion):
    rng = np.random.default_rng(1)
    table = StubTable()
    seen_empty = seen_multi = False
    for _ in range(6):
        obs = random_obs(rng)
        seen_empty |= bool((obs.counts == 0).any())
        seen_multi |= bool((obs.counts > 1).any())
        cas = TableCAS("t", table, fusion)
        table.calls = 0
        adv = cas.advise(obs)
        assert table.calls == 1, "all pairs' Q rows in one vectorised call"
        np.testing.assert_array_equal(adv, reference_advice(obs, table, fusion))
        assert np.all(adv[obs.counts == 0] == COC)
    assert seen_empty and seen_multi


def test_max_min_by_hand():
    """Two intruders whose rows make max-min, max-sum and closest choose differently."""
    rows = {100.0: [0.0, -3.0, -2.5, -9.0, -9.0, -9.0],   # the nearest intruder
            500.0: [-6.0, -1.0, -2.6, -9.0, -9.0, -9.0]}

    class Table:
        def q_values(self, states):
            return np.array([rows[round(float(r), 6)] for r in np.asarray(states)[:, 0]])

    xy = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 500.0]])
    obs = observe(xy, np.zeros(3), np.full(3, 50.0), xy + 1e4, np.array([[0, 1], [0, 2]]),
                  both_directions=False)
    # min  = [-6, -3, -2.6, -9, ...] -> MAINTAIN
    # sum  = [-6, -4, -5.1, -18, ...] -> WR
    # closest = the 100 m row -> SR
    assert TableCAS("m", Table(), "min").advise(obs)[0] == ACTION_NAMES.index("MAINTAIN")
    assert TableCAS("s", Table(), "sum").advise(obs)[0] == ACTION_NAMES.index("WR")
    assert TableCAS("c", Table(), "closest").advise(obs)[0] == ACTION_NAMES.index("SR")
    # the intruders sense nothing (directed pairs): COC
    assert np.all(TableCAS("m", Table(), "min").advise(obs)[1:] == COC)


def test_nocas_and_empty_observations():
    obs = observe(np.zeros((3, 2)) + [[0, 0], [5000, 0], [0, 5000]], np.zeros(3),
                  np.full(3, 50.0), np.ones((3, 2)), np.empty((0, 2), int))
    assert np.all(NoCAS().advise(obs) == COC)
    assert np.all(TableCAS("m", StubTable(), "min").advise(obs) == COC)
    assert np.all(TableCAS("c", StubTable(), "closest").advise(obs) == COC)


def always_sl(cfg):
    """A test CAS: strong right for everyone, named by the config."""
    return type("SL", (), {"name": str(cfg.cas.name),
                           "advise": lambda self, obs: np.full(obs.n, 0)})()


@pytest.mark.parametrize("target", ["dac.cas.no_such_factory", "no_such_module.f", None])
def test_registry_lists_valid_names_and_accepts_new_cas(target):
    cfg = compose(["cas=nocas"])
    cfg.cas._target_ = target
    with pytest.raises(ConfigError, match="cas._target_.*nocas.*vicas_closest.*vicas_multi"):
        make_cas(cfg)
    cfg.cas._target_ = f"{__name__}.always_sl"    # a new CAS: its factory's import path
    cfg.cas.name = "always_sl"
    assert make_cas(cfg).name == "always_sl"


def test_every_cas_config_option_is_registered():
    """`cas=all` / `cas=glob(*)` sweep the config group: each option names its factory."""
    options = group_options("cas")
    assert {"nocas", "vicas_closest", "vicas_multi", "vicas_sum", "mvp", "corrected_sector",
            "corrected_closest"} <= set(options)
    for name in options:
        assert callable(cas_factory(compose([f"cas={name}"]))), name


@pytest.fixture(scope="module")
def small_cfg(tmp_path_factory):
    art = tmp_path_factory.mktemp("artifacts")
    return lambda cas, *more: compose([f"cas={cas}", "mdp=small", f"paths.artifacts={art}",
                                       *more])


def test_vicas_turns_away_from_a_head_on_intruder(small_cfg):
    """A head-on intruder slightly to the left is avoided by turning right, and vice versa,
    when the geometry comes through the simulator's world frame."""
    cas = make_cas(small_cfg("vicas_multi"))
    right = {ACTION_NAMES.index("SR"), ACTION_NAMES.index("WR")}
    left = {ACTION_NAMES.index("SL"), ACTION_NAMES.index("WL")}
    for own_heading in np.deg2rad([0.0, 90.0, 217.0]):
        u = np.array([np.cos(own_heading), np.sin(own_heading)])
        n = np.array([-u[1], u[0]])  # left of the ownship
        for side, expected in ((+1, right), (-1, left)):
            xy = np.array([[300.0, -200.0], [300.0, -200.0] + 600 * u + side * 80 * n])
            heading = np.array([own_heading, own_heading + np.pi])
            obs = observe(xy, heading, np.full(2, 50.0), xy + 1e4 * u, np.array([[0, 1]]))
            assert int(cas.advise(obs)[0]) in expected


@pytest.mark.parametrize("name", ["vicas_multi", "vicas_closest", "vicas_sum"])
def test_q_dtype_key_reaches_the_table(small_cfg, name):
    """`cas.q_dtype`: float64 (the default) keeps the solved array as loaded; float32 stores
    a float32 copy that the CAS's lookups read, and the advisories of a dense snapshot agree
    (the solved table has no near ties there; tests/test_kernels.py holds the bound)."""
    default, f32 = make_cas(small_cfg(name)), make_cas(small_cfg(name, "cas.q_dtype=float32"))
    assert str(small_cfg(name).cas.q_dtype) == "float64"
    assert default.table.q.dtype == np.float64 and default.table.q_dtype == "float64"
    assert f32.table.q.dtype == np.float32 and f32.table.q_dtype == "float32"
    assert np.array_equal(f32.table.q, default.table.q.astype(np.float32))
    obs = random_obs(np.random.default_rng(5), n=200, square=3000.0)
    np.testing.assert_array_equal(f32.advise(obs), default.advise(obs))
    with pytest.raises(ConfigError, match=r"cas\.q_dtype='float16'.*float64, float32"):
        make_cas(small_cfg(name, "cas.q_dtype=float16"))
