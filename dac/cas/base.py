"""Collision-avoidance systems: one interface, a registry of factories (SPEC section 2).

A CAS maps one step's `Observations` (every sensed ownship-intruder pair, sorted by
ownship) to one advisory per aircraft: an action index into `dac.table.mdp.ACTION_NAMES`
(SR, WR, MAINTAIN, WL, SL, COC). An aircraft that senses no intruder gets COC.

The table-based CAS look up the Q rows of all pairs in ONE vectorised call and fuse them per
ownship with a segmented reduction (`np.minimum.reduceat` / `np.add.reduceat`); there is no
per-aircraft Python loop. With the table's `backend: numba` (the default) `advise` runs the
compiled kernel `dac.table.kernels.fused_advice` instead (lookup, fusion and argmax in one pass);
the numpy path stays as the reference (`backend=numpy`).

The registry is the config group: each `conf/cas/<name>.yaml` names its factory in
`cas._target_`, and `make_cas(cfg)` calls it with the whole composed config (located by
`hydra.utils.get_method`). Adding a CAS: write a factory `f(cfg) -> object with .name and
.advise(obs)` and a `conf/cas/<name>.yaml` with `name: <name>` and `_target_: module.f` (the
module is imported only when that CAS is built, so heavy imports such as torch stay out of the
table-based runs).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from hydra.errors import InstantiationException
from hydra.utils import get_method

from dac.core.config import ConfigError, group_options
from dac.table.mdp import COC, N_ACTIONS


class CAS(Protocol):
    name: str

    def advise(self, obs) -> np.ndarray:
        """(n,) int advisory of each of the obs.n aircraft."""


def segment_reduce(obs, values: np.ndarray, ufunc: np.ufunc) -> tuple[np.ndarray, np.ndarray]:
    """Reduce per-pair rows `values` (m, ...) over each ownship's pairs with `ufunc`.

    Returns (has, reduced): `has` (n,) marks the aircraft with at least one pair, `reduced`
    holds one row per such aircraft, in aircraft order.
    """
    has = obs.counts > 0
    if not has.any():
        return has, values[:0]
    return has, ufunc.reduceat(values, obs.starts[has], axis=0)


def closest_rows(obs) -> tuple[np.ndarray, np.ndarray]:
    """(has, rows): for each aircraft with intruders, the pair row of its nearest one."""
    has = obs.counts > 0
    if not has.any():
        return has, np.empty(0, dtype=np.int64)
    order = np.lexsort((obs.states[:, 0], obs.own))  # by ownship, then by range
    return has, order[obs.starts[has]]


def greedy(has: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Advisory per aircraft: argmax of the fused row where there are intruders, else COC."""
    adv = np.full(has.shape[0], COC, dtype=np.int64)
    if q.shape[0]:
        adv[has] = np.argmax(q, axis=1)
    return adv


class NoCAS:
    """No collision avoidance: every aircraft is always clear of conflict."""

    name = "nocas"

    def advise(self, obs) -> np.ndarray:
        return np.full(obs.n, COC, dtype=np.int64)


class OneStep(NamedTuple):
    """A whole airspace step of a table CAS from one kernel (`TableCAS.airspace_step`)."""

    counts: np.ndarray    # (n,) intruders each aircraft senses
    close: np.ndarray     # (k, 2) pairs i < j closer than the NMAC radius
    advisory: np.ndarray  # (n,) advisory index
    nearest: np.ndarray   # (n,) nearest sensed intruder, -1 for none


class TableCAS:
    """Utility decomposition over the pairwise Q table.

    fusion: "min" (VICASMulti: max over actions of the min over intruders), "sum" (max-sum)
    or "closest" (VICASClosest: the nearest intruder's row alone).
    """

    FUSIONS = ("min", "sum", "closest")

    def __init__(self, name: str, table, fusion: str):
        if fusion not in self.FUSIONS:
            raise ConfigError(f"cas.fusion={fusion!r}: must be one of {', '.join(self.FUSIONS)}")
        self.name = name
        self.table = table
        self.fusion = fusion

    def fused_q(self, obs) -> tuple[np.ndarray, np.ndarray]:
        """(has, q): the fused Q row (k, 6) of each aircraft that senses an intruder."""
        if self.fusion == "closest":
            has, rows = closest_rows(obs)
            states = obs.states[rows]
        else:
            states = obs.states
        q = self.table.q_values(states) if states.shape[0] else np.empty((0, N_ACTIONS))
        if self.fusion == "closest":
            return has, q
        ufunc = np.minimum if self.fusion == "min" else np.add
        return segment_reduce(obs, q, ufunc)

    def airspace_step(self, xy, heading, speed, sensing_range: float, nmac_radius: float,
                      ids=None, dest=None):
        """`OneStep` (counts, close pairs, advisory, nearest intruder) of a whole airspace step
        from positions alone, in one compiled kernel (`dac.table.kernels_airspace`, no pair arrays);
        None on the numpy backend (then the simulator senses, observes and calls `advise`).
        `ids` and `dest` (what the `mvp` CAS's step also takes) are not needed here."""
        if getattr(self.table, "backend", "numpy") != "numba":
            return None
        counts, close, _, adv, nearest = self.table.airspace_advice(
            xy, heading, speed, sensing_range, nmac_radius, self.fusion)
        return OneStep(counts, close, adv, nearest)

    def advise(self, obs) -> np.ndarray:
        if getattr(self.table, "backend", "numpy") == "numba":
            if obs.states.shape[0] == 0:
                return np.full(obs.n, COC, dtype=np.int64)
            return self.table.fused_advice(obs.states, obs.starts, obs.counts, self.fusion)[1]
        return greedy(*self.fused_q(obs))


def _table(cfg, q_dtype: str = "float64"):
    from dac.table.vi import table_from_config

    return table_from_config(cfg, progress=False, q_dtype=q_dtype)


def no_cas(cfg) -> NoCAS:
    """Factory of `cas=nocas` (conf/cas/nocas.yaml)."""
    return NoCAS()


def table_cas(cfg) -> TableCAS:
    """Factory of the table CAS (`cas=vicas_multi`, `vicas_sum`, `vicas_closest`): the Q table
    of `cfg.mdp`, stored in `cas.q_dtype` (float64 unless the config says float32)."""
    return TableCAS(str(cfg.cas.name), _table(cfg, str(cfg.cas.get("q_dtype", "float64"))),
                    str(cfg.cas.fusion))


def cas_factory(cfg):
    """The factory `cas._target_` names; a ConfigError listing the cas options if there is
    none or it cannot be imported."""
    target = cfg.cas.get("_target_")
    try:
        return get_method(str(target)) if target else None
    except (ImportError, ValueError, InstantiationException):
        return None


def check_cas(cfg) -> None:
    """`cas._target_` names an importable factory (else a ConfigError listing the options)."""
    if cas_factory(cfg) is None:
        raise ConfigError(
            f"cas._target_={cfg.cas.get('_target_')!r} (cas.name={cfg.cas.get('name')!r}): "
            f"no CAS factory; valid cas options: {', '.join(group_options('cas'))}")


def make_cas(cfg) -> CAS:
    """Build the CAS of `cfg.cas` by its factory `cas._target_`, called with `cfg`. (The
    factory is located as `hydra.utils.instantiate` locates a target, and called directly:
    instantiate would wrap the factory's own errors, a ConfigError naming the key, in an
    InstantiationException.)"""
    check_cas(cfg)
    return cas_factory(cfg)(cfg)
