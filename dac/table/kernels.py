"""Compiled (numba) hot paths: Q-table lookups, their per-ownship fusion, the transition build.

Each kernel does what a plain numpy path elsewhere does (the reference, kept selectable with
the top-level `backend: numpy` config key), one state at a time, so that no
(pairs x vertices x actions) temporary is ever materialised:

- `q_rows`: multilinear interpolation of the Q table at continuous states (`QTable.q_values`);
- `fused_advice`: interpolation -> per-ownship fusion (min, sum or closest) -> argmax
  (`TableCAS.advise`);
- `transition_rows`: the sigma-point successors of a chunk of grid states, their interpolation
  weights and the merged sparse rows (`vi.build_transition`);
- `bellman_sweep`: one value-iteration sweep fused into one pass over T (`vi.value_iteration`);
- `pair_states` + `pair_theta`: the sensed pairs sorted by ownship and their relative states
  (`dac.sim.traffic.observe`), bit for bit the numpy path's (see `pair_states`).

Grids are passed as flat per-axis arrays (lo, hi, spacing, n, periodic, stride); the
arithmetic of a bracket (clamp or wrap, snap onto a node, lower node, fraction) follows
`dac.table.grid.Axis.bracket` operation for operation, and corners are visited in the order of
`Grid.interpolants` (a corner of zero weight adds nothing and is skipped, as pruning does).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dac.core.geometry import TWO_PI
from dac.table.grid import SNAP
from dac.table.mdp import N_ACTIONS

if N_ACTIONS != 6:   # bellman_sweep sums the six rows of a state side by side
    raise ImportError(f"dac.table.kernels.bellman_sweep is written for 6 actions, not {N_ACTIONS}")

FUSION_CODES = {"min": 0, "sum": 1, "closest": 2}
MAX_DIMS = 5
MAX_CORNERS = 1 << MAX_DIMS


def axis_arrays(grid) -> tuple:
    """The flat per-axis arrays of a `dac.table.grid.Grid` that the kernels take."""
    axes = grid.axes
    return (np.array([a.lo for a in axes], dtype=np.float64),
            np.array([a.hi for a in axes], dtype=np.float64),
            np.array([a.spacing for a in axes], dtype=np.float64),
            np.array([a.n for a in axes], dtype=np.int64),
            np.array([a.periodic for a in axes], dtype=np.bool_),
            np.asarray(grid.strides, dtype=np.int64))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def bracket(xi, lo, hi, sp, n, per):
    """(lower node, upper node, fraction) of the coordinate xi on one axis of n nodes.

    `dac.table.grid.Axis.bracket` operation for operation: clamp (or wrap a periodic axis), snap
    onto a node within SNAP, lower node, fraction. An axis of one node gives (0, 0, 0.0).
    """
    if n == 1:
        return 0, 0, 0.0
    if per:
        # np.mod(x, 2pi) is x itself on [0, 2pi), where observed angles already lie
        u = (xi if 0.0 <= xi < TWO_PI else xi % TWO_PI) / sp
    else:
        u = (min(max(xi, lo), hi) - lo) / sp
    # nearest node (np.rint differs only at half-integers, which are never within SNAP)
    nearest = math.floor(u + 0.5)
    if abs(u - nearest) < SNAP:
        u = nearest
    if per:
        base = math.floor(u)
        frac = u - base
        lower = int(base)
        if lower < 0 or lower >= n:   # u lies in [0, n]: this is np.mod(lower, n)
            lower %= n
        upper = lower + 1
        if upper == n:
            upper = 0
    else:
        lower = min(max(int(math.floor(u)), 0), n - 2)
        frac = min(max(u - lower, 0.0), 1.0)
        upper = lower + 1
    return lower, upper, frac


@njit(cache=True, nogil=True, error_model="numpy")
def corners(x, lo, hi, sp, nn, per, strides, idx, w):
    """Vertices (idx) and weights (w) of the point x (d,); returns how many."""
    k = 1
    idx[0] = 0
    w[0] = 1.0
    for i in range(lo.shape[0]):
        lower, upper, frac = bracket(x[i], lo[i], hi[i], sp[i], nn[i], per[i])
        stride = strides[i]
        if frac == 0.0:
            for j in range(k):
                idx[j] += lower * stride
        elif frac == 1.0:
            for j in range(k):
                idx[j] += upper * stride
        else:
            # each axis doubles the corners: lower ones first, then the upper ones
            for j in range(k):
                idx[k + j] = idx[j] + upper * stride
                w[k + j] = w[j] * frac
                idx[j] += lower * stride
                w[j] = w[j] * (1.0 - frac)
            k *= 2
    return k


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def add_row(acc, wj, q, r):
    """acc (six scalars) + wj * q[r]: one corner's share of an interpolated Q row."""
    return (acc[0] + wj * q[r, 0], acc[1] + wj * q[r, 1], acc[2] + wj * q[r, 2],
            acc[3] + wj * q[r, 3], acc[4] + wj * q[r, 4], acc[5] + wj * q[r, 5])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def corner_row(q, idx, w, k):
    """The interpolated Q row sum_j w[j] q[idx[j]] over k corners, as six scalars."""
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(k):
        acc = add_row(acc, w[j], q, idx[j])
    return acc


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def fuse_row(fusion, first, f0, f1, f2, f3, f4, f5, a0, a1, a2, a3, a4, a5):
    """The fused row so far (f) with one more intruder's row (a): the first row is taken as
    it is; then fusion 0 = elementwise min, 1 = sum (2, closest, replaces: pass first)."""
    if first:
        return a0, a1, a2, a3, a4, a5
    if fusion == 0:
        return min(f0, a0), min(f1, a1), min(f2, a2), min(f3, a3), min(f4, a4), min(f5, a5)
    return f0 + a0, f1 + a1, f2 + a2, f3 + a3, f4 + a4, f5 + a5


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def argmax6(f0, f1, f2, f3, f4, f5):
    """The index of the largest of six values, the first on ties (np.argmax's rule)."""
    best_a, best_v = 0, f0
    if f1 > best_v:
        best_a, best_v = 1, f1
    if f2 > best_v:
        best_a, best_v = 2, f2
    if f3 > best_v:
        best_a, best_v = 3, f3
    if f4 > best_v:
        best_a, best_v = 4, f4
    if f5 > best_v:
        best_a = 5
    return best_a


@njit(cache=True, nogil=True, error_model="numpy")
def q_rows(states, q, lo, hi, sp, nn, per, strides, rho_max, q_term):
    """Q rows (m, 6) at states (m, >=d); the first d = len(lo) columns index the grid."""
    m = states.shape[0]
    out = np.empty((m, N_ACTIONS))
    idx = np.empty(MAX_CORNERS, dtype=np.int64)
    w = np.empty(MAX_CORNERS)
    for p in range(m):
        if states[p, 0] > rho_max:
            for a in range(N_ACTIONS):
                out[p, a] = q_term[a]
            continue
        k = corners(states[p], lo, hi, sp, nn, per, strides, idx, w)
        a0, a1, a2, a3, a4, a5 = corner_row(q, idx, w, k)
        out[p, 0], out[p, 1], out[p, 2] = a0, a1, a2
        out[p, 3], out[p, 4], out[p, 5] = a3, a4, a5
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def fused_advice(states, starts, counts, q, lo, hi, sp, nn, per, strides, rho_max, q_term,
                 fusion, coc):
    """Per aircraft: the fused Q row (n, 6) and the advisory (n,).

    The pairs of aircraft i are rows starts[i]:starts[i] + counts[i] of `states`; fusion
    0 = min over its intruders, 1 = sum, 2 = the row of its nearest intruder (first on a
    tie in range). Advisory: argmax of the fused row (first on ties), `coc` with no pair.
    """
    n = starts.shape[0]
    fused = np.zeros((n, N_ACTIONS))
    adv = np.full(n, coc, dtype=np.int64)
    idx = np.empty(MAX_CORNERS, dtype=np.int64)
    w = np.empty(MAX_CORNERS)
    for i in range(n):
        c = counts[i]
        if c == 0:
            continue
        s0 = starts[i]
        if fusion == 2:
            best = s0
            for p in range(s0 + 1, s0 + c):
                if states[p, 0] < states[best, 0]:
                    best = p
            s0 = best
            c = 1
        f0 = f1 = f2 = f3 = f4 = f5 = 0.0
        for p in range(s0, s0 + c):
            if states[p, 0] > rho_max:
                a0, a1, a2 = q_term[0], q_term[1], q_term[2]
                a3, a4, a5 = q_term[3], q_term[4], q_term[5]
            else:
                k = corners(states[p], lo, hi, sp, nn, per, strides, idx, w)
                a0, a1, a2, a3, a4, a5 = corner_row(q, idx, w, k)
            f0, f1, f2, f3, f4, f5 = fuse_row(fusion, p == s0, f0, f1, f2, f3, f4, f5,
                                              a0, a1, a2, a3, a4, a5)
        fused[i, 0], fused[i, 1], fused[i, 2] = f0, f1, f2
        fused[i, 3], fused[i, 4], fused[i, 5] = f3, f4, f5
        adv[i] = argmax6(f0, f1, f2, f3, f4, f5)
    return fused, adv


@njit(cache=True, nogil=True, error_model="numpy")
def _wrap_2pi(a):
    r = a % TWO_PI
    return 0.0 if r >= TWO_PI else r


@njit(cache=True, nogil=True, error_model="numpy")
def transition_rows(states, turn, offsets, sigma_w, dt, rho_max, lo, hi, sp, nn, per, strides,
                    n_states):
    """Sparse rows (CSR pieces) of P(s' | s, a) for grid states (m, 5) under one action.

    `turn` (11,) is the turn rate of each sigma point (rad/s; the action's rate plus its
    offset, or COC's law), `offsets` (11, 5) the sigma offsets, `sigma_w` (11,) their
    weights. Successors beyond rho_max (relative tolerance 1e-9) are terminal and dropped.
    Returns (indptr (m+1,), indices int32, data): per row the merged vertices in ascending
    order, exact zeros dropped (what scipy's sum_duplicates + eliminate_zeros leave). The two
    arrays are views on the scratch buffers, sized for the worst case: only their touched
    pages are resident, and a copy here would fault every page in a second time.
    """
    m = states.shape[0]
    n_sigma = offsets.shape[0]
    cap = m * n_sigma * MAX_CORNERS
    cols = np.empty(cap, dtype=np.int32)
    vals = np.empty(cap)
    indptr = np.zeros(m + 1, dtype=np.int64)
    slot = np.full(n_states, -1, dtype=np.int64)   # position of a column in the current row
    idx = np.empty(MAX_CORNERS, dtype=np.int64)
    w = np.empty(MAX_CORNERS)
    x = np.empty(5)
    limit = rho_max * (1.0 + 1e-9)
    # each sine and cosine once per distinct angle, the same libm call on the same input (so
    # the same bits): the own turn's once per call, theta's and psi's again only when the
    # sigma point changes them (4 times each of 11 per state)
    turn_angle = turn * dt          # the own turn of each sigma point over the step (rad)
    cos_ta = np.cos(turn_angle)
    sin_ta = np.sin(turn_angle)
    ptr = 0
    for r in range(m):
        row_start = ptr
        rho = states[r, 0]
        last_theta = last_psi = np.nan
        cos_theta = sin_theta = cos_psi = sin_psi = 0.0
        for k in range(n_sigma):
            theta = states[r, 1] + offsets[k, 1]
            psi = states[r, 2] + offsets[k, 2]
            if theta != last_theta:
                cos_theta, sin_theta, last_theta = math.cos(theta), math.sin(theta), theta
            if psi != last_psi:
                cos_psi, sin_psi, last_psi = math.cos(psi), math.sin(psi), psi
            v_own = states[r, 3] + offsets[k, 3]
            v_int = states[r, 4] + offsets[k, 4]
            ta = turn_angle[k]
            step_own = v_own * dt
            step_int = v_int * dt
            dx = rho * cos_theta + step_int * cos_psi - step_own * cos_ta[k]
            dy = rho * sin_theta + step_int * sin_psi - step_own * sin_ta[k]
            nrho = math.hypot(dx, dy)
            if nrho > limit:
                continue
            x[0] = nrho
            x[1] = _wrap_2pi(math.atan2(dy, dx) - ta)
            x[2] = _wrap_2pi(psi - ta)
            x[3] = v_own
            x[4] = v_int
            nc = corners(x, lo, hi, sp, nn, per, strides, idx, w)
            for j in range(nc):
                wj = w[j] * sigma_w[k]
                if wj == 0.0:
                    continue
                col = idx[j]
                pos = slot[col]
                if pos < 0:
                    slot[col] = ptr
                    cols[ptr] = col
                    vals[ptr] = wj
                    ptr += 1
                else:
                    vals[pos] += wj
        # ascending columns within the row (a short insertion sort keeps cols and vals paired)
        for a in range(row_start + 1, ptr):
            c = cols[a]
            v = vals[a]
            b = a - 1
            while b >= row_start and cols[b] > c:
                cols[b + 1] = cols[b]
                vals[b + 1] = vals[b]
                b -= 1
            cols[b + 1] = c
            vals[b + 1] = v
        for a in range(row_start, ptr):
            slot[cols[a]] = -1
        indptr[r + 1] = ptr
    return indptr, cols[:ptr], vals[:ptr]


@njit(cache=True, nogil=True, error_model="numpy")
def bellman_sweep(indptr, indices, data, reward, q, v, discount, q_out, v_out, lo, hi):
    """One synchronous Bellman sweep over the states lo:hi, fused into one pass.

    For each state s and action a: `q_out[a, s] = reward[a, s] + discount * (T[a n + s] . v)`
    (the row's products summed in stored order from 0.0, as scipy's CSR product does, so the
    bits are those of `reward + discount * (T @ v)`), then `v_out[s] = max_a q_out[a, s]`.
    Returns max |q_out - q| over the block (the sweep's residual there). Reading T once per
    sweep with no (6, n) temporaries is what makes it faster than the scipy path.

    The six rows of a state are summed side by side, one accumulator each, over their common
    length, then each row's tail alone: every row still adds its products in stored order
    (the same bits), but six independent chains of adds overlap where one row's chain waits
    on the latency of each add (benchmarks/speed/bench_vi.py, docs/changelog.md).
    """
    n = v.shape[0]
    residual = 0.0
    acc = np.empty(N_ACTIONS)
    for s in range(lo, hi):
        b0, b1, b2 = indptr[s], indptr[n + s], indptr[2 * n + s]
        b3, b4, b5 = indptr[3 * n + s], indptr[4 * n + s], indptr[5 * n + s]
        common = min(indptr[s + 1] - b0, indptr[n + s + 1] - b1, indptr[2 * n + s + 1] - b2,
                     indptr[3 * n + s + 1] - b3, indptr[4 * n + s + 1] - b4,
                     indptr[5 * n + s + 1] - b5)
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0
        for j in range(common):
            a0 += data[b0 + j] * v[indices[b0 + j]]
            a1 += data[b1 + j] * v[indices[b1 + j]]
            a2 += data[b2 + j] * v[indices[b2 + j]]
            a3 += data[b3 + j] * v[indices[b3 + j]]
            a4 += data[b4 + j] * v[indices[b4 + j]]
            a5 += data[b5 + j] * v[indices[b5 + j]]
        acc[0], acc[1], acc[2], acc[3], acc[4], acc[5] = a0, a1, a2, a3, a4, a5
        best = -np.inf
        for a in range(N_ACTIONS):
            row = a * n + s
            total = acc[a]
            for j in range(indptr[row] + common, indptr[row + 1]):   # the row's tail
                total += data[j] * v[indices[j]]
            value = reward[a, s] + discount * total
            change = abs(value - q[a, s])
            if change > residual:
                residual = change
            q_out[a, s] = value
            if value > best:
                best = value
        v_out[s] = best
    return residual


@njit(cache=True, nogil=True, error_model="numpy")
def pair_states(xy, heading, speed, pairs, both_directions):
    """Directed pairs sorted by ownship and their states but theta (`traffic.observe`).

    The rows are those of numpy's stable argsort of the ownship column of the directed pairs
    [pairs; pairs[:, ::-1]] (or `pairs` alone without `both_directions`): a counting sort
    that places the directed pairs by ownship in the order they come. Per row: rho =
    hypot(dx, dy) (libm's, as np.hypot), psi wrapped to [0, 2pi) as `geometry.wrap_2pi`, the
    two speeds; column 1 (theta) is left for `pair_theta`, because np.arctan2 is not libm's
    atan2 on every machine (numpy's SIMD atan2 differs from it by an ulp at some inputs).
    The two rows of a pair share one hypot: their differences are the same up to sign, and
    hypot takes the absolute values first. Returns (own (m,), intruder (m,), states (m, 5),
    dx (m,), dy (m,)).
    """
    n = xy.shape[0]
    k = pairs.shape[0]
    m = 2 * k if both_directions else k
    nxt = np.zeros(n + 1, dtype=np.int64)   # nxt[i + 1] counts, then the next row of i
    for p in range(k):
        nxt[pairs[p, 0] + 1] += 1
        if both_directions:
            nxt[pairs[p, 1] + 1] += 1
    for i in range(n):
        nxt[i + 1] += nxt[i]
    own = np.empty(m, dtype=np.int64)
    intr = np.empty(m, dtype=np.int64)
    # row of "pairs[p, 0] senses pairs[p, 1]", then of the reverse direction
    fwd = _place_pairs(pairs, 0, nxt, own, intr)
    rev = _place_pairs(pairs, 1, nxt, own, intr) if both_directions else fwd
    states = np.empty((m, 5))
    dx = np.empty(m)
    dy = np.empty(m)
    for p in range(k):
        i = pairs[p, 0]
        j = pairs[p, 1]
        ex = xy[j, 0] - xy[i, 0]
        ey = xy[j, 1] - xy[i, 1]
        rho = math.hypot(ex, ey)
        r = fwd[p]
        dx[r] = ex
        dy[r] = ey
        states[r, 0] = rho
        states[r, 1] = 0.0
        states[r, 2] = wrap_2pi_diff(heading[j] - heading[i])
        states[r, 3] = speed[i]
        states[r, 4] = speed[j]
        if both_directions:
            r = rev[p]
            # computed, not negated: x - x is +0.0 both ways, and atan2 sees the sign of 0
            dx[r] = xy[i, 0] - xy[j, 0]
            dy[r] = xy[i, 1] - xy[j, 1]
            states[r, 0] = rho
            states[r, 1] = 0.0
            states[r, 2] = wrap_2pi_diff(heading[i] - heading[j])
            states[r, 3] = speed[j]
            states[r, 4] = speed[i]
    return own, intr, states, dx, dy


@njit(cache=True, nogil=True, error_model="numpy")
def _place_pairs(pairs, col, nxt, own, intr):
    """Rows of the directed pairs "pairs[p, col] senses the other" in the counting sort:
    each takes its ownship's next free row (nxt, advanced); returns the row of each pair."""
    rows = np.empty(pairs.shape[0], dtype=np.int64)
    for p in range(pairs.shape[0]):
        o = pairs[p, col]
        r = nxt[o]
        nxt[o] = r + 1
        own[r] = o
        intr[r] = pairs[p, 1 - col]
        rows[p] = r
    return rows


@njit(cache=True, nogil=True, error_model="numpy")
def wrap_2pi_diff(a):
    """`_wrap_2pi` bit for bit, without fmod where a lies in (-2pi, 2pi) but is not 0.

    There fmod(a, 2pi) is a itself, so Python's (and np.mod's) a % 2pi is a for a > 0 and
    the rounded a + 2pi for a < 0; zeros take the general path (-0.0 % 2pi is +0.0).
    """
    if 0.0 < a < TWO_PI:
        return a
    if -TWO_PI < a < 0.0:
        r = a + TWO_PI
        return 0.0 if r >= TWO_PI else r
    return _wrap_2pi(a)


@njit(cache=True, nogil=True, error_model="numpy")
def pair_theta(states, bearing, heading, own):
    """Column 1 of `states`: theta = wrap_2pi(bearing - own heading), bearing = np.arctan2."""
    for r in range(own.shape[0]):
        states[r, 1] = wrap_2pi_diff(bearing[r] - heading[own[r]])
