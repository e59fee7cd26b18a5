"""Guards of dac.cas.base found unguarded by the mutation sample: the table CAS factory's name and
q_dtype default, the config errors' keys and values, and a duck-typed table's airspace step."""

import numpy as np
import pytest

from dac.cas.base import TableCAS, check_cas, make_cas
from dac.core.config import ConfigError, compose
from dac.sim.airspace import Airspace
from dac.table.vi import QTable


@pytest.fixture(scope="module")
def cfg_of(small_outputs):
    """Composed configs sharing the session's outputs folder (the small table solved once)."""
    return lambda *more: compose(["mdp=small", f"paths.outputs={small_outputs}", *more])


@pytest.mark.parametrize("name, fusion", [("vicas_multi", "min"), ("vicas_sum", "sum"),
                                          ("vicas_closest", "closest")])
def test_table_cas_carries_the_config_name(cfg_of, small_table, name, fusion):
    """The built CAS is named by `cas.name` (what results and reports are keyed by) and
    flies the option's fusion."""
    cas = make_cas(cfg_of(f"cas={name}"))
    assert cas.name == name
    assert cas.fusion == fusion


def test_table_cas_without_q_dtype_key_stores_float64(cfg_of, small_table):
    """A cas config lacking `q_dtype` (the key is optional: results.DEFAULT_FREE_KEYS) gets
    the float64 table, the solved values unchanged."""
    cfg = cfg_of("cas=vicas_multi", "~cas.q_dtype")
    assert "q_dtype" not in cfg.cas
    cas = make_cas(cfg)
    assert cas.table.q_dtype == "float64"
    assert cas.table.q.dtype == np.float64
    np.testing.assert_array_equal(cas.table.q, small_table.q)


def test_unknown_fusion_names_the_key_and_the_choices():
    """A bad fusion is a ConfigError naming `cas.fusion`, the value and the valid choices."""
    with pytest.raises(ConfigError, match=r"cas\.fusion='max': must be one of min, sum, closest"):
        TableCAS("x", None, "max")


def test_missing_factory_error_reports_the_cas_name(cfg_of):
    """The no-factory error states the config's actual `cas.name` next to the bad target."""
    cfg = cfg_of("cas=vicas_sum")
    cfg.cas._target_ = "dac.cas.no_such_factory"
    with pytest.raises(ConfigError, match=r"\(cas\.name='vicas_sum'\): no CAS factory; "
                                          r"valid cas options: .*vicas_multi"):
        check_cas(cfg)


class RowsOnly:
    """A duck-typed table: `q_values` alone (no `backend`, no compiled kernels)."""

    def __init__(self, table):
        self.table = table

    def q_values(self, states):
        return self.table.q_values(states)


def test_duck_typed_table_flies_the_numpy_path_on_the_numba_backend(small_table):
    """A table without `backend` has no one-kernel step (`airspace_step` is None), so an
    airspace on the default numba backend senses, observes and calls `advise`: the same run
    as the numpy-backend QTable (the reference path)."""
    cfg = ["mdp=small", "rate=60", "sim.duration_s=40", "sim.n_initial=120",
           "sim.square_m=4000"]
    duck = TableCAS("vicas_multi", RowsOnly(small_table), "min")
    xy = np.array([[0.0, 0.0], [500.0, 0.0]])
    assert duck.airspace_step(xy, np.zeros(2), np.full(2, 50.0), 1000.0, 150.0) is None
    run = Airspace(compose(cfg), duck).run()
    assert run.backend == "numba"
    ref_table = QTable(small_table.grid, small_table.model, small_table.q, backend="numpy")
    ref = Airspace(compose([*cfg, "backend=numpy"]), TableCAS("vicas_multi", ref_table, "min"))
    got, want = run.summary(), ref.run().summary()
    assert got["alert_frac"] > 0.05     # the table did steer
    np.testing.assert_equal(got, want)  # (NaN-aware: an empty recorder column is NaN)


def test_missing_factory_error_reports_the_bad_target(cfg_of):
    """The no-factory error quotes the configured `cas._target_` value itself, so the user
    sees which target failed to import."""
    cfg = cfg_of("cas=vicas_multi")
    cfg.cas._target_ = "dac.cas.no_such_factory"
    with pytest.raises(ConfigError, match=r"^cas\._target_='dac\.cas\.no_such_factory' "
                                          r"\(cas\.name='vicas_multi'\)"):
        check_cas(cfg)


@pytest.mark.parametrize("fusion", TableCAS.FUSIONS)
def test_numba_table_with_no_sensed_pair_advises_coc_to_every_aircraft(small_table, fusion):
    """Three aircraft 5 km apart sense nothing: on the compiled (numba) table each of them
    gets COC, one int advisory per aircraft, as the numpy-backend table gives."""
    from dac.sim.traffic import observe
    from dac.table.mdp import COC

    assert small_table.backend == "numba"
    xy = np.array([[0.0, 0.0], [5000.0, 0.0], [0.0, 5000.0]])
    obs = observe(xy, np.zeros(3), np.full(3, 50.0), xy + 1e4, np.empty((0, 2), np.int64))
    assert obs.states.shape[0] == 0
    adv = TableCAS("vicas", small_table, fusion).advise(obs)
    np.testing.assert_array_equal(adv, [COC, COC, COC])
    assert adv.dtype.kind == "i"
    ref_table = QTable(small_table.grid, small_table.model, small_table.q, backend="numpy")
    np.testing.assert_array_equal(adv, TableCAS("vicas", ref_table, fusion).advise(obs))
