"""Collision-avoidance systems: one interface, a registry of factories (SPEC section 2).

A CAS maps one step's `Observations` (every sensed ownship-intruder pair, sorted by
ownship) to one advisory per aircraft: an action index into `dac.mdp.ACTION_NAMES`
(SR, WR, MAINTAIN, WL, SL, COC). An aircraft that senses no intruder gets COC.

The table-based CAS look up the Q rows of all pairs in ONE vectorised call and fuse them per
ownship with a segmented reduction (`np.minimum.reduceat` / `np.add.reduceat`); there is no
per-aircraft Python loop. With the table's `backend: numba` (the default) `advise` runs the
compiled kernel `dac.kernels.fused_advice` instead (lookup, fusion and argmax in one pass);
the numpy path stays as the reference (`backend=numpy`).

Adding a CAS: write a factory `f(cfg) -> object with .name and .advise(obs)` and add it to
`CAS_FACTORIES` under its config name (the `cas.name` of its `conf/cas/<name>.yaml`), e.g.

    CAS_FACTORIES["corrected_sector"] = lazy("dac.correction.cas:corrected_sector")

(`lazy` imports the module only when that CAS is built, so heavy imports such as torch stay
out of the table-based runs).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Protocol

import numpy as np

from dac.config import ConfigError
from dac.mdp import COC, N_ACTIONS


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

    def airspace_step(self, xy, heading, speed, sensing_range: float, nmac_radius: float):
        """(counts, close pairs, advisory) of a whole airspace step from positions alone,
        in one compiled kernel (`dac.kernels_airspace`, no pair arrays); None on the numpy
        backend (then the simulator senses, observes and calls `advise`)."""
        if getattr(self.table, "backend", "numpy") != "numba":
            return None
        counts, close, _, adv = self.table.airspace_advice(xy, heading, speed, sensing_range,
                                                           nmac_radius, self.fusion)
        return counts, close, adv

    def advise(self, obs) -> np.ndarray:
        if getattr(self.table, "backend", "numpy") == "numba":
            if obs.states.shape[0] == 0:
                return np.full(obs.n, COC, dtype=np.int64)
            return self.table.fused_advice(obs.states, obs.starts, obs.counts, self.fusion)[1]
        return greedy(*self.fused_q(obs))


def _table(cfg, q_dtype: str = "float64"):
    from dac.vi import table_from_config

    return table_from_config(cfg, progress=False, q_dtype=q_dtype)


def _table_cas(cfg) -> TableCAS:
    # cas.q_dtype: the table's storage for lookups (float64 unless the config says float32)
    return TableCAS(str(cfg.cas.name), _table(cfg, str(cfg.cas.get("q_dtype", "float64"))),
                    str(cfg.cas.fusion))


def lazy(target: str) -> Callable:
    """A factory that imports `module:attribute` only when called."""

    def factory(cfg):
        module, attr = target.split(":")
        return getattr(importlib.import_module(module), attr)(cfg)

    factory.__qualname__ = f"lazy({target})"
    return factory


CAS_FACTORIES: dict[str, Callable] = {
    "nocas": lambda cfg: NoCAS(),
    "vicas_closest": _table_cas,
    "vicas_multi": _table_cas,
    "vicas_sum": _table_cas,
    # deep correction (dac.correction.policy): loads the trained network, or trains it once
    "corrected_sector": lazy("dac.correction.policy:corrected_cas"),
    "corrected_closest": lazy("dac.correction.policy:corrected_cas"),
    "mvp": lazy("dac.mvp:mvp_cas"),   # geometric baseline: state-based detection + MVP
}


def cas_names() -> list[str]:
    return sorted(CAS_FACTORIES)


def check_cas_name(name: str) -> None:
    if name not in CAS_FACTORIES:
        raise ConfigError(f"cas.name={name!r}: unknown CAS; valid: {', '.join(cas_names())}")


def make_cas(cfg) -> CAS:
    """Build the CAS named by `cfg.cas.name` from its registered factory."""
    name = str(cfg.cas.name)
    check_cas_name(name)
    return CAS_FACTORIES[name](cfg)
