"""Rectangular state grid with periodic angle axes and multilinear interpolation.

`Grid.interpolants(points)` returns, for each continuous point, the flat indices of the
2^d surrounding grid vertices and their non-negative weights summing to 1. Off the grid a
bounded axis is clamped to its end points; a periodic axis wraps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dac.core.config import check_tree, require
from dac.core.geometry import TWO_PI

# snap a coordinate onto a node when this close (in units of the spacing), so that points
# on a node get a single vertex with weight exactly 1
SNAP = 1e-9


@dataclass(frozen=True)
class Axis:
    """One evenly spaced axis: `n` points from `lo` to `hi`, or over [0, 2pi) if periodic."""

    name: str
    lo: float
    hi: float
    n: int
    periodic: bool = False

    @property
    def spacing(self) -> float:
        if self.periodic:
            return TWO_PI / self.n
        return (self.hi - self.lo) / (self.n - 1) if self.n > 1 else 1.0

    @property
    def points(self) -> np.ndarray:
        if self.periodic:
            return np.arange(self.n) * self.spacing
        return np.linspace(self.lo, self.hi, self.n)

    def bracket(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lower node, upper node and the weight of the upper node for coordinates `x`."""
        x = np.asarray(x, dtype=float)
        if self.n == 1:
            zero = np.zeros(x.shape, dtype=np.int64)
            return zero, zero, np.zeros(x.shape)
        if self.periodic:
            u = np.mod(x, TWO_PI) / self.spacing
        else:
            u = (np.clip(x, self.lo, self.hi) - self.lo) / self.spacing
        nearest = np.rint(u)
        u = np.where(np.abs(u - nearest) < SNAP, nearest, u)
        if self.periodic:
            base = np.floor(u)
            frac = u - base
            lower = np.mod(base.astype(np.int64), self.n)
            upper = np.mod(lower + 1, self.n)
        else:
            lower = np.clip(np.floor(u).astype(np.int64), 0, self.n - 2)
            frac = np.clip(u - lower, 0.0, 1.0)
            upper = lower + 1
        return lower, upper, frac


class Grid:
    """Tensor-product grid over the pairwise state [rho, theta, psi, v_own, v_int]."""

    AXES = ("rho", "theta", "psi", "v_own", "v_int")
    PERIODIC = ("theta", "psi")

    def __init__(self, axes: list[Axis]):
        self.axes = tuple(axes)
        self.shape = tuple(a.n for a in self.axes)
        self.n_states = int(np.prod(self.shape))
        self.strides = np.array(
            [int(np.prod(self.shape[i + 1 :])) for i in range(len(self.shape))], dtype=np.int64
        )

    @classmethod
    def from_config(cls, grid_cfg) -> Grid:
        """Build from the `mdp.grid` config, checking every size and range."""
        check_tree(grid_cfg, "mdp.grid")
        axes = []
        for name in cls.AXES:
            require(name in grid_cfg, f"mdp.grid.{name}", "missing axis", None)
            spec = grid_cfg[name]
            n = spec["n"]   # a positive integer: dac.core.config.RULES
            if name in cls.PERIODIC:
                axes.append(Axis(name, 0.0, TWO_PI, n, periodic=True))
                continue
            lo, hi = float(spec["min"]), float(spec["max"])
            require(hi >= lo, f"mdp.grid.{name}.max", f"must be >= min ({lo})", hi)
            require(n == 1 or hi > lo, f"mdp.grid.{name}.n", "must be 1 when min == max", n)
            axes.append(Axis(name, lo, hi, n))
        return cls(axes)

    @property
    def rho_max(self) -> float:
        return self.axes[0].hi

    def states(self) -> np.ndarray:
        """All grid states (n_states, d), in flat-index (C) order."""
        mesh = np.meshgrid(*[a.points for a in self.axes], indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    def interpolants(self, points: np.ndarray, prune: bool = False
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Flat vertex indices (m, 2^d) int64 and weights (m, 2^d) of points (m, d).

        Vertices are the binary corners (lower, upper node) of the axes, the first axis the
        most significant. With `prune`, an axis on which every point sits on a node adds no
        corners (so fewer than 2^d columns come back); the interpolant is the same.
        """
        points = np.asarray(points, dtype=float)
        m = points.shape[0]
        # corners on the leading axis keep numpy's inner loops long (over points)
        indices = np.zeros((1, m), dtype=np.int64)
        weights = np.ones((1, m))
        for i, axis in enumerate(self.axes):
            lower, upper, frac = axis.bracket(points[:, i])
            stride = self.strides[i]
            if prune and not frac.any():
                indices = indices + lower * stride
                continue
            # each axis doubles the corners: (k, m) -> (2k, m)
            indices = np.concatenate([indices + lower * stride, indices + upper * stride])
            weights = np.concatenate([weights * (1.0 - frac), weights * frac])
        return np.ascontiguousarray(indices.T), np.ascontiguousarray(weights.T)

    def interpolate(self, values: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Multilinear interpolation of per-state `values` (n_states, ...) at `points`."""
        indices, weights = self.interpolants(points)
        gathered = values[indices]  # (m, 2^d, ...)
        w = weights.reshape(weights.shape + (1,) * (gathered.ndim - 2))
        return (gathered * w).sum(axis=1)
