"""Does a float32 Q table (`cas.q_dtype=float32`) change any advisory beyond ties?

    python benchmarks/diagnostics/q_dtype.py [--states 1000000] [--max-intruders 8] \
        [--duration 1000]
        [--rate 60] [--no-fly] [hydra overrides]

The table of the config (the artifact, float64) is looked up twice with the compiled kernels,
stored as float64 and as float32 (weights and sums float64 in both), and the advisories of
VICASMulti (min fusion), VICASClosest and VICASSum compared on

(a) `--states` random relative states, uniform over the grid's box (rho in [0, rho_max],
    theta and psi in [0, 2pi), both speeds over their axes): each state alone (one
    intruder: the three fusions agree), every grid node alone (where the table's own ties
    are), and the random states grouped into ownships of 1..`--max-intruders` intruders
    (uniform);
(b) every step of an airspace run (`rate`, `--duration` s, flown by VICASMulti on the
    float64 table): each step's observations, every fusion (the traffic is VICASMulti's).
    Unless `--no-fly`, each of the three CAS then flies the run on the float64 and on the
    float32 table, and the trajectories (every step's positions and headings, bitwise) and
    summaries are compared.

For every advisory that differs, the float64 fused row's gap between its own argmax a and
the float32 argmax b, and the top-2 gap, relative: (q(1) - q(2)) / max(|q(1)|, |q(2)|)
(0 where both are 0). A "near tie" is a relative top-2 gap <= 1e-6.

The rounding bound (derived in the docstring of tests/test_kernels.py's float32 test): a
stored value moves by at most 2^-24 of its magnitude, so an interpolated Q(s, a) moves by at
most E(s, a) = 2^-24 sum_j w_j |q_ja| (the lookup of |Q|), a min over intruders by at most
the max of their E, a sum by the sum; an advisory can change from a to b only where
Q(a) - Q(b) <= E(a) + E(b). Every differing advisory is checked against it.

(d) memory: bytes of the stored table and of the speed sub-table the airspace reads.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import time

import numpy as np

from dac.cas.base import TableCAS
from dac.core.config import compose
from dac.sim.airspace import Airspace
from dac.table.vi import QTable, table_from_config

FUSIONS = ("min", "closest", "sum")
NAMES = {"min": "VICASMulti", "closest": "VICASClosest", "sum": "VICASSum"}
U32 = 2.0 ** -24 + 2.0 ** -45   # float32 rounding, plus a cushion for the float64 sums
NEAR = 1e-6


def rel_top2(q: np.ndarray) -> np.ndarray:
    top = np.sort(q, axis=1)
    q1, q2 = top[:, -1], top[:, -2]
    scale = np.maximum(np.abs(q1), np.abs(q2))
    return np.where(scale > 0, (q1 - q2) / np.where(scale > 0, scale, 1.0), 0.0)


def fused_bound(abs_rows: np.ndarray, states: np.ndarray, starts: np.ndarray,
                counts: np.ndarray, fusion: str) -> np.ndarray:
    """(n, 6) bound E of each aircraft's fused row (zeros where it senses no one)."""
    n = starts.shape[0]
    out = np.zeros((n, 6))
    has = counts > 0
    if not has.any():
        return out
    if fusion == "closest":
        own = np.repeat(np.arange(n), counts)
        order = np.lexsort((states[:, 0], own))
        out[has] = abs_rows[order[starts[has]]]
    else:
        ufunc = np.maximum if fusion == "min" else np.add
        out[has] = ufunc.reduceat(abs_rows, starts[has], axis=0)
    return out


class Tally:
    """Counts of one fusion over many lookups."""

    def __init__(self):
        self.advisories = self.differ = self.exact = self.near = self.beyond_bound = 0
        self.max_rel_gap = 0.0      # largest relative top-2 gap among differing advisories
        self.max_err_ratio = 0.0    # max |Q32 - Q64| / E over every entry
        # exposure: float64 rows tied, near-tied, and within the bound (could flip)
        self.ties64 = self.near64 = self.could_flip = 0
        self.calls = 0
        self.examples = []   # (call, rel top-2 gap, Q64(a64) - Q64(a32), bound), first 5

    def add(self, has, f64, a64, f32, a32, bound):
        self.calls += 1
        self.advisories += int(has.sum())
        err = np.abs(f32 - f64)[has]
        e = bound[has]
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(e > 0, err / np.where(e > 0, e, 1.0), np.where(err > 0, np.inf, 0))
        if ratio.size:
            self.max_err_ratio = max(self.max_err_ratio, float(ratio.max()))
        rows = f64[has]
        g_all = rel_top2(rows)
        self.ties64 += int((g_all == 0).sum())
        self.near64 += int((g_all <= NEAR).sum())
        order = np.argsort(-rows, axis=1, kind="stable")[:, :2]
        i = np.arange(rows.shape[0])
        q1, q2 = rows[i, order[:, 0]], rows[i, order[:, 1]]
        self.could_flip += int((q1 - q2 <= e[i, order[:, 0]] + e[i, order[:, 1]]).sum())
        d = np.flatnonzero(a64 != a32)
        if d.size == 0:
            return
        self.differ += d.size
        g = rel_top2(f64[d])
        self.exact += int((g == 0).sum())
        self.near += int((g <= NEAR).sum())
        self.max_rel_gap = max(self.max_rel_gap, float(g.max()))
        a, b = a64[d], a32[d]
        gap, lim = f64[d, a] - f64[d, b], bound[d, a] + bound[d, b]
        self.beyond_bound += int((gap > lim).sum())
        for k in range(min(d.size, 5 - len(self.examples))):
            self.examples.append((self.calls, float(g[k]), float(gap[k]), float(lim[k])))

    def line(self, name):
        return (f"{name:>13}: {self.advisories:>10,} advisories, {self.differ:>5} differ "
                f"({self.exact} exact ties, {self.near} near ties <= {NEAR:g} rel, "
                f"{self.differ - self.near} beyond); largest rel top-2 gap of a differing one "
                f"{self.max_rel_gap:.2e}; beyond the rounding bound {self.beyond_bound}; "
                f"max |dQ| / bound {self.max_err_ratio:.3f}\n{'':>17}float64 rows: "
                f"{self.ties64} exactly tied, {self.near64} near ties, {self.could_flip} with "
                f"the top-2 gap within the bound (could flip)")


def random_box_states(rng, grid, m):
    rho, theta, psi, v_own, v_int = grid.axes
    return np.column_stack([
        rng.uniform(0.0, grid.rho_max, m), rng.uniform(0.0, 2 * np.pi, m),
        rng.uniform(0.0, 2 * np.pi, m), rng.uniform(v_own.lo, v_own.hi, m),
        rng.uniform(v_int.lo, v_int.hi, m)])


def compare(t64, t32, tabs, states, starts, counts, tallies, fusions=FUSIONS):
    abs_rows = tabs.q_values(states) * U32
    for fusion in fusions:
        f64, a64 = t64.fused_advice(states, starts, counts, fusion)
        f32, a32 = t32.fused_advice(states, starts, counts, fusion)
        bound = fused_bound(abs_rows, states, starts, counts, fusion)
        tallies[fusion].add(counts > 0, f64, a64, f32, a32, bound)


def fly(cfg, table, fusion, on_obs=None):
    """(digest of every step's positions and headings, summary) of one airspace run;
    `on_obs(obs)` sees each step's observations before the CAS advises."""

    class Hooked(TableCAS):
        def advise(self, obs):
            if on_obs is not None and obs.states.shape[0]:
                on_obs(obs)
            return super().advise(obs)

    sim = Airspace(cfg, Hooked(NAMES[fusion], table, fusion))
    digest = hashlib.sha256()
    while sim.t < sim.n_steps:
        sim.step()
        digest.update(sim.xy.tobytes())
        digest.update(sim.heading.tobytes())
    return digest.hexdigest(), sim.summary()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1_000_000)
    ap.add_argument("--max-intruders", type=int, default=8)
    ap.add_argument("--duration", type=float, default=1000.0)
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--no-fly", action="store_true")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    cfg = compose(args.overrides)
    base = table_from_config(cfg, progress=False)
    grid, model, q = base.grid, base.model, base.q
    t64 = QTable(grid, model, q, backend="numba", q_dtype="float64")
    t32 = QTable(grid, model, q, backend="numba", q_dtype="float32")
    tabs = QTable(grid, model, np.abs(q), backend="numba")
    print(f"mdp={cfg.mdp.name} states={grid.n_states:,} Q in [{q.min():.4g}, {q.max():.4g}] "
          f"load={os.getloadavg()}")
    print(f"(d) table: float64 {t64.q.nbytes / 1e6:.2f} MB, float32 {t32.q.nbytes / 1e6:.2f} MB")

    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    states = random_box_states(rng, grid, args.states)
    one = {f: Tally() for f in FUSIONS}
    ones = np.ones(args.states, dtype=np.int64)
    compare(t64, t32, tabs, states, np.arange(args.states), ones, one)
    counts = rng.integers(1, args.max_intruders + 1, args.states)
    counts = counts[np.cumsum(counts) <= args.states]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    grouped = {f: Tally() for f in FUSIONS}
    compare(t64, t32, tabs, states[:counts.sum()], starts, counts, grouped)
    print(f"(a) {args.states:,} random states uniform over the grid's box "
          f"({time.perf_counter() - t0:.1f} s)")
    print(f"  one intruder each (fusion-free): {one['min'].line('any CAS')}")
    nodes = grid.states()
    at_nodes = {f: Tally() for f in FUSIONS}
    compare(t64, t32, tabs, nodes, np.arange(nodes.shape[0]),
            np.ones(nodes.shape[0], dtype=np.int64), at_nodes)
    print(f"  every grid node ({nodes.shape[0]:,} states, one intruder each): "
          f"{at_nodes['min'].line('any CAS')}")
    print(f"  grouped into {counts.size:,} ownships of 1..{args.max_intruders} intruders:")
    for f in FUSIONS:
        print("  " + grouped[f].line(NAMES[f]))

    overrides = [*args.overrides, f"rate={args.rate:g}", f"sim.duration_s={args.duration:g}",
                 "sim.progress=false"]
    fly_cfg = compose(overrides)
    tallies = {f: Tally() for f in FUSIONS}
    pairs = []

    def record(obs):
        pairs.append(obs.states.shape[0])
        compare(t64, t32, tabs, obs.states, obs.starts, obs.counts, tallies)

    t0 = time.perf_counter()
    fly(fly_cfg, t64, "min", record)
    print(f"(b) airspace rate={args.rate:g} {args.duration:g} s flown by VICASMulti float64: "
          f"{len(pairs)} steps with pairs, {np.mean(pairs):,.0f} directed pairs per step "
          f"(max {max(pairs):,}) ({time.perf_counter() - t0:.1f} s); every fusion on its steps:")
    for f in FUSIONS:
        print("  " + tallies[f].line(NAMES[f]))
    if args.no_fly:
        return
    print("  each CAS on its own airspace (flown on float64; float32 compared every step), "
          "then flown on float32:")
    for f in FUSIONS:
        own = {g: Tally() for g in FUSIONS}

        def record_own(obs, own=own, f=f):
            compare(t64, t32, tabs, obs.states, obs.starts, obs.counts, own, (f,))

        (h64, s64), (h32, s32) = fly(fly_cfg, t64, f, record_own), fly(fly_cfg, t32, f)
        print("  " + own[f].line(NAMES[f]))
        for ex in own[f].examples:
            print(f"{'':>17}differs at the {ex[0]}-th step with pairs: rel top-2 gap {ex[1]:.2e}, "
                  f"Q64(a64) - Q64(a32) = {ex[2]:.3e} <= bound E(a64) + E(a32) = {ex[3]:.3e}")
        keys = [k for k in s64 if k != "wall_s"]
        diff = [f"{k}={s64[k]!r}/{s32[k]!r}" for k in keys if s64[k] != s32[k]]
        print(f"{'':>17}flown on float32: trajectories (positions and headings of every step) "
              f"{'bitwise identical' if h64 == h32 else 'differ'}, summary "
              f"{'identical' if not diff else 'differs: ' + ', '.join(diff)}")
    sub = t32._speed_slice(np.array([[100.0, 0.0, 0.0, 50.0, 50.0]]))
    sub64 = t64._speed_slice(np.array([[100.0, 0.0, 0.0, 50.0, 50.0]]))
    print(f"(d) speed sub-table (cruise 50 m/s, what the airspace reads): float64 "
          f"{sub64[1].nbytes / 1e6:.2f} MB, float32 {sub[1].nbytes / 1e6:.2f} MB; "
          f"load={os.getloadavg()}")


if __name__ == "__main__":
    main()
