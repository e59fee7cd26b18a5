"""Compiled kernels of the corrected CAS's airspace step (sense, encode, Q_lo, forward).

The reference (`CorrectedCAS` on `backend=numpy`, and its numpy encoding `dac.cas.encoding`)
is: the k-d tree's sensed pairs, `traffic.observe`'s pairwise states, `Encoder.encode`'s slot
selection and scaling, `slot_q_lo` (or `all_q_lo`) over the table's lookups, the torch
network and an argmax. Here:

- `sensed_pairs` lists every aircraft's sensed intruders from the cell grid of
  `dac.table.kernels_airspace` (no k-d tree, no sort): the offsets (dx, dy) = intruder minus
  ownship, each ownship's rows contiguous; also the counts, the NMAC pairs and the nearest
  intruder the step's metrics and recorder take;
- `pair_rows` forms their states as `kernels.pair_states` + `pair_theta` do (rho by libm's
  hypot, psi and theta wrapped by `wrap_2pi_diff`), theta from the bearings np.arctan2 gave
  (numpy's, as `geometry.relative_state` takes them: its SIMD atan2 is not libm's);
- `encode_q_lo` selects the slots, scales them into the float32 network input and fuses the
  slots' (or every sensed intruder's) Q rows by the min, with `kernels.corners` and
  `corner_row` (on a (rho, theta, psi) sub-table `kernels_airspace._interp3`, the same
  arithmetic unrolled): that of `kernels.q_rows`, so the same rows bit for bit;
- `mlp_forward` is the network's forward in float32, one sgemm per layer (weights copied
  out of the torch module once), an alternative to torch's (`cas.forward`): the same
  function, not the same rounding (the bias is added after the sum, the sums run in BLAS's
  order), so its values differ from torch's in the last bits (about 1e-7 relative) and an
  advisory can differ where two corrected action values are that close.

Per ownship, the slots, Q_lo and the input are those of the reference bit for bit, up to the
order of the intruders within an ownship, which decides only between intruders at exactly
the same range (tests/test_correction_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dac.core.geometry import TWO_PI
from dac.table.kernels import MAX_CORNERS, corner_row, corners, wrap_2pi_diff
from dac.table.kernels_airspace import (
    SCAN_CELLS,
    _close_pairs,
    _interp3,
    cell_grid,
    cell_positions,
    scan_candidates,
)

N_SLOTS = 4
SLOT_DIM = 5
N_ACT = 6
HALF_PI = np.pi / 2


@njit(cache=True, nogil=True, error_model="numpy")
def sensed_pairs(xy, sensing_range, nmac_radius):
    """Every aircraft's sensed intruders (range <= sensing_range, as `traffic.sense_pairs`).

    Returns (starts (n + 1,), intruder (m,), dx (m,), dy (m,), close (k, 2), nearest (n,)):
    the intruders of ownship i are rows starts[i]:starts[i + 1], in the order the cell scan
    finds them, with their offsets intruder minus ownship (m); close: the pairs i < j closer
    than nmac_radius, by i then j; nearest: each ownship's nearest sensed intruder by
    hypot range (-1 for none; on an exact tie, the first found)."""
    n = xy.shape[0]
    starts = np.zeros(n + 1, dtype=np.int64)
    nearest = np.full(n, -1, dtype=np.int64)
    n_close = np.zeros(n, dtype=np.int64)
    if n == 0:
        return (starts, np.empty(0, dtype=np.int64), np.empty(0), np.empty(0),
                np.empty((0, 2), dtype=np.int64), nearest)
    ncx, ncy, size, x0, y0, start, members = cell_grid(xy, sensing_range / SCAN_CELLS)
    reach = int(math.ceil(sensing_range / size))
    cell_x, cell_y = cell_positions(xy, members)
    far = sensing_range * sensing_range * (1.0 + 1e-9)
    inner = sensing_range * sensing_range * (1.0 - 1e-9)
    nmac_lo = nmac_radius * nmac_radius * (1.0 - 1e-9)
    nmac_hi = nmac_radius * nmac_radius * (1.0 + 1e-9)
    cand_t = np.empty(n, dtype=np.int64)
    cand_d2 = np.empty(n)
    cand_dx = np.empty(n)
    cand_dy = np.empty(n)
    cap = 8 * n + 16
    intr = np.empty(cap, dtype=np.int64)
    out_dx = np.empty(cap)
    out_dy = np.empty(cap)
    rows = 0
    for i in range(n):
        xi, yi = xy[i, 0], xy[i, 1]
        cx = min(int((xi - x0) / size), ncx - 1)
        cy = min(int((yi - y0) / size), ncy - 1)
        m = scan_candidates(xi, yi, cx, cy, reach, ncx, ncy, size, x0, y0, far, start, cell_x,
                            cell_y, cand_t, cand_dx, cand_dy, cand_d2)
        if rows + m > cap:
            while rows + m > cap:
                cap *= 2
            intr2 = np.empty(cap, dtype=np.int64)
            dx2 = np.empty(cap)
            dy2 = np.empty(cap)
            intr2[:rows] = intr[:rows]
            dx2[:rows] = out_dx[:rows]
            dy2[:rows] = out_dy[:rows]
            intr, out_dx, out_dy = intr2, dx2, dy2
        near = math.inf
        first = rows
        nc = 0
        for p in range(m):
            j = members[cand_t[p]]
            if j == i:
                continue
            d2, dx, dy = cand_d2[p], cand_dx[p], cand_dy[p]
            if d2 > inner and math.hypot(dx, dy) > sensing_range:
                continue
            if d2 < nmac_hi and j > i and (d2 < nmac_lo or math.hypot(dx, dy) < nmac_radius):
                nc += 1
            near = min(near, d2)
            intr[rows] = j
            out_dx[rows] = dx
            out_dy[rows] = dy
            rows += 1
        starts[i + 1] = rows
        n_close[i] = nc
        if rows > first:
            best = math.inf
            for r in range(first, rows):
                if out_dx[r] * out_dx[r] + out_dy[r] * out_dy[r] <= near * (1.0 + 1e-12):
                    rho = math.hypot(out_dx[r], out_dy[r])
                    if rho < best:
                        nearest[i], best = intr[r], rho
    close = _close_pairs(xy, n_close, nmac_radius, ncx, ncy, size, x0, y0, start, members,
                         cell_x, cell_y)
    return starts, intr[:rows].copy(), out_dx[:rows].copy(), out_dy[:rows].copy(), close, nearest


@njit(cache=True, nogil=True, error_model="numpy")
def pair_rows(starts, intr, dx, dy, bearing, heading, speed):
    """The pairwise states (m, 5) [rho, theta, psi, v_own, v_int] of `sensed_pairs`' rows, as
    `kernels.pair_states` + `pair_theta` form them (bearing: np.arctan2(dy, dx))."""
    m = intr.shape[0]
    states = np.empty((m, 5))
    for i in range(starts.shape[0] - 1):
        for r in range(starts[i], starts[i + 1]):
            j = intr[r]
            states[r, 0] = math.hypot(dx[r], dy[r])
            states[r, 1] = wrap_2pi_diff(bearing[r] - heading[i])
            states[r, 2] = wrap_2pi_diff(heading[j] - heading[i])
            states[r, 3] = speed[i]
            states[r, 4] = speed[j]
    return states


@njit(cache=True, nogil=True, error_model="numpy")
def encode_q_lo(states, starts, dest, dest_scale, sensing_range, closest, all_q, scale, q, lo,
                hi, sp, nn, per, strides, rho_max, q_term):
    """Network input (n, 23) float32, Q_lo (n, 6) and whether any slot is filled (n,).

    The rows of ownship i are states[starts[i]:starts[i + 1]] (any order; those beyond
    `sensing_range` are skipped). closest: the 4 nearest, nearest first (else sector: the
    nearest whose theta lies in each quarter, `encoding.select_slots`); a tie of ranges goes
    to the earlier row. scale (5,): the slot scales; dest (n, 3) the destination features
    (`encoding.destination_features`), its distances divided by dest_scale (n,). Q_lo: the
    min over the filled slots (all_q: over every sensed intruder) of their Q rows, `q_term`
    where there is none; rows beyond rho_max are `q_term` (`kernels.q_rows`)."""
    n = starts.shape[0] - 1
    x = np.zeros((n, N_SLOTS * SLOT_DIM + 3), dtype=np.float32)
    q_lo = np.empty((n, N_ACT))
    sensed = np.zeros(n, dtype=np.bool_)
    idx = np.empty(MAX_CORNERS, dtype=np.int64)
    w = np.empty(MAX_CORNERS)
    pick = np.empty(N_SLOTS, dtype=np.int64)
    for i in range(n):
        for k in range(N_SLOTS):
            pick[k] = -1
        s0, s1 = starts[i], starts[i + 1]
        if closest:
            # the 4 nearest by selection, each the first of the least range left
            for k in range(N_SLOTS):
                best, br = -1, math.inf
                for r in range(s0, s1):
                    rho = states[r, 0]
                    if rho > sensing_range or rho >= br:
                        continue
                    taken = False
                    for kk in range(k):
                        if pick[kk] == r:
                            taken = True
                    if not taken:
                        best, br = r, rho
                pick[k] = best
        else:
            for r in range(s0, s1):
                rho = states[r, 0]
                if rho > sensing_range:
                    continue
                g = min(int(states[r, 1] // HALF_PI), N_SLOTS - 1)
                if pick[g] < 0 or rho < states[pick[g], 0]:
                    pick[g] = r
        f0 = f1 = f2 = f3 = f4 = f5 = math.inf
        any_slot = False
        for k in range(N_SLOTS):
            r = pick[k]
            if r < 0:
                continue
            any_slot = True
            for c in range(SLOT_DIM):
                x[i, k * SLOT_DIM + c] = states[r, c] / scale[c]
            if not all_q:
                a0, a1, a2, a3, a4, a5 = _row(states, r, q, lo, hi, sp, nn, per, strides,
                                              rho_max, q_term, idx, w)
                f0, f1, f2 = min(f0, a0), min(f1, a1), min(f2, a2)
                f3, f4, f5 = min(f3, a3), min(f4, a4), min(f5, a5)
        if all_q:
            for r in range(s0, s1):
                if states[r, 0] > sensing_range:
                    continue
                a0, a1, a2, a3, a4, a5 = _row(states, r, q, lo, hi, sp, nn, per, strides,
                                              rho_max, q_term, idx, w)
                f0, f1, f2 = min(f0, a0), min(f1, a1), min(f2, a2)
                f3, f4, f5 = min(f3, a3), min(f4, a4), min(f5, a5)
        if not any_slot:
            f0, f1, f2, f3, f4, f5 = q_term[0], q_term[1], q_term[2], q_term[3], q_term[4], \
                q_term[5]
        sensed[i] = any_slot
        q_lo[i, 0], q_lo[i, 1], q_lo[i, 2] = f0, f1, f2
        q_lo[i, 3], q_lo[i, 4], q_lo[i, 5] = f3, f4, f5
        x[i, N_SLOTS * SLOT_DIM] = dest[i, 0] / np.pi
        x[i, N_SLOTS * SLOT_DIM + 1] = dest[i, 1] / dest_scale[i]
        x[i, N_SLOTS * SLOT_DIM + 2] = dest[i, 2] / dest_scale[i]
    return x, q_lo, sensed


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _row(states, r, q, lo, hi, sp, nn, per, strides, rho_max, q_term, idx, w):
    """The Q row of state r as six scalars (`kernels.q_rows`' arithmetic)."""
    if states[r, 0] > rho_max:
        return q_term[0], q_term[1], q_term[2], q_term[3], q_term[4], q_term[5]
    if lo.shape[0] == 3:   # the (rho, theta, psi) sub-table: the unrolled 8 corners
        return _interp3(q, states[r, 0], states[r, 1], states[r, 2], lo, hi, sp, nn, per,
                        strides)
    k = corners(states[r], lo, hi, sp, nn, per, strides, idx, w)
    return corner_row(q, idx, w, k)


# rows per sgemm of `mlp_forward`: OpenBLAS shares a product among its threads once
# rows x in x out passes its threshold (64 x 64 x 64 = 262,144), and on busy cores its
# threads only contend; 96 rows keep every layer of the default network (in, out <= 64)
# below it, on one thread
MLP_ROWS = 96


@njit(cache=True, nogil=True, error_model="numpy")
def mlp_forward(x, weights, biases, head_w, head_b, dueling):
    """The correction network's output (n, 6) float32 at inputs x (n, d) float32.

    weights / biases: the trunk's layers (W transposed, (in, out), and (out,)), ReLU after
    each; head_w (width, 7) and head_b (7,): the value column 0 then the 6 advantages
    (dueling: value + advantage - mean advantage), or (width, 6) / (6,) for a plain head.
    Each layer is one BLAS sgemm (np.dot) per MLP_ROWS rows, then its bias."""
    n = x.shape[0]
    out = np.empty((n, N_ACT), dtype=np.float32)
    for r0 in range(0, n, MLP_ROWS):
        r1 = min(r0 + MLP_ROWS, n)
        z = np.ascontiguousarray(x[r0:r1])
        for layer in range(len(weights)):
            y = np.dot(z, weights[layer])
            b = biases[layer]
            for i in range(r1 - r0):
                for j in range(y.shape[1]):
                    v = y[i, j] + b[j]
                    y[i, j] = v if v > 0.0 else np.float32(0.0)
            z = y
        h = np.dot(z, head_w)
        for i in range(r1 - r0):
            if dueling:
                mean = np.float32(0.0)
                for a in range(N_ACT):
                    mean += h[i, 1 + a] + head_b[1 + a]
                mean = mean / np.float32(N_ACT)
                value = h[i, 0] + head_b[0]
                for a in range(N_ACT):
                    out[r0 + i, a] = value + (h[i, 1 + a] + head_b[1 + a]) - mean
            else:
                for a in range(N_ACT):
                    out[r0 + i, a] = h[i, a] + head_b[a]
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def track_destinations(ids, xy, heading, dest, bearing, step, seen_ids, seen, tolerance):
    """Each flight's destination features (n, 3) (`encoding.destination_features`, bearing:
    np.arctan2 of dest - xy), its nominal route length (n,) and the memory of this step.

    The previous distance and route length of a flight come from `seen` (rows (x, y, distance
    to destination, route length, one step's flight), ids `seen_ids`, both ascending by id)
    where the flight is there and moved one step's flight since (to `tolerance`, relative);
    any other flight has just taken off: both are its distance now. ids ascending; step (n,)
    m: the flight each flies this step (speed x dt)."""
    n = ids.shape[0]
    feats = np.empty((n, 3))
    route = np.empty(n)
    memory = np.empty((n, 5))
    p = 0
    for i in range(n):
        ex = dest[i, 0] - xy[i, 0]
        ey = dest[i, 1] - xy[i, 1]
        dist = math.hypot(ex, ey)
        prev, length = dist, dist
        while p < seen_ids.shape[0] and seen_ids[p] < ids[i]:
            p += 1
        if p < seen_ids.shape[0] and seen_ids[p] == ids[i]:
            moved = math.hypot(xy[i, 0] - seen[p, 0], xy[i, 1] - seen[p, 1])
            if abs(moved - seen[p, 4]) <= tolerance * seen[p, 4]:
                prev, length = seen[p, 2], seen[p, 3]
        feats[i, 0] = (heading[i] - bearing[i] + np.pi) % TWO_PI - np.pi   # geometry.wrap_pi
        feats[i, 1] = dist
        feats[i, 2] = prev
        route[i] = length
        memory[i, 0], memory[i, 1] = xy[i, 0], xy[i, 1]
        memory[i, 2], memory[i, 3], memory[i, 4] = dist, length, step[i]
    return feats, route, memory


@njit(cache=True, nogil=True, error_model="numpy")
def corrected_advice(q_lo, delta, w_c, sensed, coc_when_clear, coc):
    """Advisories (n,): argmax (the first on ties, a NaN first, as np.argmax) of
    (1 - w_c) Q_lo + w_c delta (delta float32, taken to float64; none: Q_lo alone), COC
    where nothing is sensed if coc_when_clear."""
    n = q_lo.shape[0]
    adv = np.empty(n, dtype=np.int64)
    keep = 1.0 - w_c
    for i in range(n):
        if coc_when_clear and not sensed[i]:
            adv[i] = coc
            continue
        best, best_v = 0, -math.inf
        for a in range(N_ACT):
            v = q_lo[i, a]
            if delta.shape[0]:
                v = keep * v + w_c * np.float64(delta[i, a])
            if v != v:
                best = a
                break
            if a == 0 or v > best_v:
                best, best_v = a, v
        adv[i] = best
    return adv
