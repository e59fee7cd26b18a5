"""One compiled kernel for a table CAS's whole airspace step (sense, observe, look up, fuse).

`airspace_advice` does, per ownship and without materialising any pair array, what
`traffic.sense_pairs` (k-d tree) + `traffic.observe` + `kernels.fused_advice` + the step's
NMAC pair test do together: a uniform grid of cells (a third of the sensing range wide; a
whole range for the sum) holds the aircraft; each ownship visits the cells that reach within
its sensing range, lists the intruders there, then interpolates the Q table at each one's
relative state (`kernels.corners`, the same arithmetic as `fused_advice`) and fuses the rows
(min, sum or nearest). The min skips the intruders whose cell floor (`row_floors`) lies above
the fused row so far: they cannot lower it. Ownships are shared among numba's threads
(`sim.threads`; a sweep's jobs run one thread each): their outputs do not depend on it.

Against the reference path (tests/test_kernels_airspace.py): the sensed pairs and counts are
the same; theta takes libm's atan2 where the reference takes numpy's (which differs from it
by an ulp at some inputs), and the intruders of an ownship come in another order (this
changes the last bits of a "sum" fusion, never a "min" one). Fused Q rows agree to 1e-9
relative and the advisories are the same up to ties at that level.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from dac.table.kernels import (
    MAX_CORNERS,
    add_row,
    argmax6,
    bracket,
    corner_row,
    corners,
    fuse_row,
    wrap_2pi_diff,
)
from dac.table.mdp import N_ACTIONS


@njit(cache=True, nogil=True, error_model="numpy")
def cell_grid(xy, cell):
    """Aircraft bucketed into square cells of side >= `cell` (m) over their bounding box.

    Returns (ncx, ncy, size, x0, y0, start (ncx * ncy + 1,), members (n,)): the aircraft of
    cell c = cx * ncy + cy are members[start[c]:start[c + 1]], in index order. The side grows
    beyond `cell` only if the box would need more than 4 n + 16 cells.
    """
    n = xy.shape[0]
    x0, y0 = xy[:, 0].min(), xy[:, 1].min()
    wx, wy = xy[:, 0].max() - x0, xy[:, 1].max() - y0
    size = cell
    while (int(wx / size) + 1) * (int(wy / size) + 1) > 4 * n + 16:
        size *= 2.0
    ncx, ncy = int(wx / size) + 1, int(wy / size) + 1
    which = np.empty(n, dtype=np.int64)
    start = np.zeros(ncx * ncy + 1, dtype=np.int64)
    for i in range(n):
        cx = min(int((xy[i, 0] - x0) / size), ncx - 1)
        cy = min(int((xy[i, 1] - y0) / size), ncy - 1)
        which[i] = cx * ncy + cy
        start[which[i] + 1] += 1
    for c in range(ncx * ncy):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for i in range(n):
        members[fill[which[i]]] = i
        fill[which[i]] += 1
    return ncx, ncy, size, x0, y0, start, members


@njit(cache=True, nogil=True, error_model="numpy")
def cell_positions(xy, members):
    """(x, y) of the aircraft in `cell_grid`'s member order: a candidate scan reads them
    contiguously."""
    n = members.shape[0]
    cell_x = np.empty(n)
    cell_y = np.empty(n)
    for t in range(n):
        cell_x[t] = xy[members[t], 0]
        cell_y[t] = xy[members[t], 1]
    return cell_x, cell_y


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def cell_gap(origin, size, g, p):
    """The gap (m) from coordinate p to cell column (or row) g of a `cell_grid` starting at
    `origin` with cells `size` wide: 0 inside it. A cell whose x and y gaps put it beyond a
    range holds nobody within that range."""
    return max(origin + g * size - p, p - (origin + (g + 1) * size), 0.0)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def scan_candidates(xi, yi, cx, cy, reach, ncx, ncy, size, x0, y0, far, start, cell_x, cell_y,
                    cand_t, cand_x, cand_y, cand_d2):
    """The candidates around (xi, yi) m, in cell (cx, cy) of a `cell_grid`: the cells within
    `reach` of it whose gap is within the squared range `far` (m^2), their aircraft in cell
    order. Each is written (cell-order index, offset m, squared range m^2) and kept when
    within `far`, without a branch to mispredict on a test a third to a half of them pass.
    Returns how many were kept, at the front of the arrays."""
    m = 0
    for gx in range(max(cx - reach, 0), min(cx + reach + 1, ncx)):
        ex = cell_gap(x0, size, gx, xi)
        for gy in range(max(cy - reach, 0), min(cy + reach + 1, ncy)):
            ey = cell_gap(y0, size, gy, yi)
            if ex * ex + ey * ey > far:   # the whole cell is out of range
                continue
            g = gx * ncy + gy
            for t in range(start[g], start[g + 1]):
                dx = cell_x[t] - xi
                dy = cell_y[t] - yi
                d2 = dx * dx + dy * dy
                cand_t[m] = t
                cand_x[m] = dx
                cand_y[m] = dy
                cand_d2[m] = d2
                m += d2 <= far
    return m


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _axis_nodes(xi, lo, hi, sp, n, per):
    """(node, upper node, fraction, one node only) of xi on one axis (`kernels.bracket`).

    An axis whose fraction is exactly 0 or 1 has one node, returned as the first."""
    lower, upper, frac = bracket(xi, lo, hi, sp, n, per)
    if frac == 1.0:
        return upper, upper, frac, True
    return lower, upper, frac, frac == 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dot8(q, a, r, w):
    """Action a's value at eight corners (rows r, weights w: 8-tuples in `corners`' order)."""
    return (0.0 + w[0] * q[r[0], a] + w[1] * q[r[1], a] + w[2] * q[r[2], a]
            + w[3] * q[r[3], a] + w[4] * q[r[4], a] + w[5] * q[r[5], a]
            + w[6] * q[r[6], a] + w[7] * q[r[7], a])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _interp3(q, r0, r1, r2, lo, hi, sp, nn, per, strides):
    """The Q row at (rho, theta, psi) on a 3-axis grid, bit for bit `kernels.q_rows`.

    `corners` visits the corners in the order of a 3-bit counter (bit a: the upper node of
    axis a) and multiplies their weights axis by axis from 1.0; an axis whose fraction is
    exactly 0 or 1 has one node (its other corners are skipped). So does this, unrolled."""
    # an axis with one node: its "lower" is that node, and it has no upper corner
    l0, u0, f0, one0 = _axis_nodes(r0, lo[0], hi[0], sp[0], nn[0], per[0])
    l1, u1, f1, one1 = _axis_nodes(r1, lo[1], hi[1], sp[1], nn[1], per[1])
    l2, u2, f2, one2 = _axis_nodes(r2, lo[2], hi[2], sp[2], nn[2], per[2])
    s0, s1, s2 = strides[0], strides[1], strides[2]
    if not (one0 or one1 or one2):
        # the usual case, all eight corners: straight-line code (1.0 * g0 is g0 exactly)
        g0, h0 = 1.0 - f0, f0
        g1, h1 = 1.0 - f1, f1
        g2, h2 = 1.0 - f2, f2
        p0, p1 = l0 * s0, u0 * s0
        q0, q1 = l1 * s1, u1 * s1
        t0, t1 = l2 * s2, u2 * s2
        w0, w1, w2, w3 = g0 * g1 * g2, h0 * g1 * g2, g0 * h1 * g2, h0 * h1 * g2
        w4, w5, w6, w7 = g0 * g1 * h2, h0 * g1 * h2, g0 * h1 * h2, h0 * h1 * h2
        r0, r1, r2, r3 = p0 + q0 + t0, p1 + q0 + t0, p0 + q1 + t0, p1 + q1 + t0
        r4, r5, r6, r7 = p0 + q0 + t1, p1 + q0 + t1, p0 + q1 + t1, p1 + q1 + t1
        rows = (r0, r1, r2, r3, r4, r5, r6, r7)
        weights = (w0, w1, w2, w3, w4, w5, w6, w7)
        return (_dot8(q, 0, rows, weights), _dot8(q, 1, rows, weights),
                _dot8(q, 2, rows, weights), _dot8(q, 3, rows, weights),
                _dot8(q, 4, rows, weights), _dot8(q, 5, rows, weights))
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for c in range(8):
        b0, b1, b2 = c & 1, (c >> 1) & 1, (c >> 2) & 1
        if (b0 and one0) or (b1 and one1) or (b2 and one2):
            continue
        w = 1.0
        r = 0
        if not one0:
            w = w * (f0 if b0 else 1.0 - f0)
        r += (u0 if b0 else l0) * s0
        if not one1:
            w = w * (f1 if b1 else 1.0 - f1)
        r += (u1 if b1 else l1) * s1
        if not one2:
            w = w * (f2 if b2 else 1.0 - f2)
        r += (u2 if b2 else l2) * s2
        acc = add_row(acc, w, q, r)
    return acc


def row_floors(q, nn, strides) -> tuple[np.ndarray, np.ndarray]:
    """The least Q value (over actions) of each interpolation cell of a 3-axis table, over
    its (rho, psi) corners whatever theta (n_rho, n_psi), and over its (rho, theta, psi)
    corners (n_rho, n_theta, n_psi): the bounds `airspace_advice` skips intruders with. Cell
    (i, j, k) spans nodes i..i+1 (the last rho cell: its node alone), j..j+1 and k..k+1
    (periodic angles wrap)."""
    n0, n1, n2 = (int(v) for v in nn)
    s0, s1, s2 = (int(v) for v in strides)
    rows = (np.arange(n0)[:, None, None] * s0 + np.arange(n1)[None, :, None] * s1
            + np.arange(n2)[None, None, :] * s2)
    node = q[rows].min(axis=3)                                     # (n0, n1, n2)
    up = np.minimum(node, np.concatenate([node[1:], node[-1:]]))   # rho i and i + 1
    up = np.minimum(up, np.roll(up, -1, axis=1))                   # theta j and j + 1
    cell3 = np.minimum(up, np.roll(up, -1, axis=2))                # psi k and k + 1
    return np.ascontiguousarray(cell3.min(axis=1)), np.ascontiguousarray(cell3)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _floor_cell(xi, lo, sp, n, per):
    """The `row_floors` cell on one axis whose nodes include every node `bracket` can give
    xi: floor((xi - lo) / sp), clamped to the last cell (a non-periodic axis: its last
    interval). Snapping moves xi at most to the node above, which the cell holds."""
    if per:
        c = int(math.floor(xi / sp))   # `bracket` wraps from 0
        return min(max(c, 0), n - 1)
    c = int(math.floor((xi - lo) / sp))
    return min(max(c, 0), n - 2)


# the sensing scan's cells per sensing range (min and closest fusions)
SCAN_CELLS = 3

# ownship ranges per thread (the dense part of the airspace is not spread evenly over them),
# and the fewest aircraft worth waking the other threads for
CHUNKS_PER_THREAD = 8
PARALLEL_MIN_AIRCRAFT = 256

# an intruder is skipped only if its floor exceeds the fused row's largest value by this much
# (relative): far above the rounding of an 8-corner interpolation (about 1e-15)
FLOOR_MARGIN = 1e-9


@njit(cache=True, nogil=True, error_model="numpy")
def airspace_advice(xy, heading, speed, sensing_range, nmac_radius, q, lo, hi, sp, nn, per,
                    strides, rho_max, q_term, fusion, coc, floor2, floor3, threads):
    """One step of a table CAS over all n aircraft: (counts, close, fused, advisory, nearest,
    rows), on `threads` threads (numba's; 1: this one alone).

    xy (n, 2) m, heading (n,) rad, speed (n,) m/s. counts (n,): intruders each aircraft
    senses (range <= sensing_range); close (k, 2): the pairs i < j closer than nmac_radius,
    by i then j; fused (n, 6): the fused Q row (fusion 0 = min over intruders, 1 = sum,
    2 = the nearest intruder's row, first on a tie); advisory (n,): its argmax (first on
    ties), `coc` for an aircraft that senses nobody; nearest (n,): each aircraft's nearest
    sensed intruder (-1 for none; on an exact tie of ranges, the first found); rows (n,): the
    intruder rows each aircraft interpolated or took from `q_term`. The grid arrays are those
    of `kernels.axis_arrays` (a 3-axis grid reads states' first three columns).

    Each ownship first lists its sensed intruders, then fuses their rows. The min fusion
    starts from the nearest intruder and skips an intruder whose cell floor (`row_floors`:
    floor2 from its rho and psi before the atan2, then floor3 with its theta; (0, 0) and
    (0, 0, 0) arrays: never skip) exceeds every value of the fused row so far: none of its
    values could lower the min, so the fused row is bit for bit the one without skipping.
    Every output of an ownship depends on it alone, so they are the same whatever `threads`.
    """
    n = xy.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    n_close = np.zeros(n, dtype=np.int64)
    fused = np.zeros((n, N_ACTIONS))
    adv = np.full(n, coc, dtype=np.int64)
    nearest = np.full(n, -1, dtype=np.int64)
    rows = np.zeros(n, dtype=np.int64)
    if n == 0:
        return counts, np.empty((0, 2), dtype=np.int64), fused, adv, nearest, rows
    # cells a third of the sensing range wide, and only those that reach within it, hold
    # about half the candidates of 3 x 3 range-wide cells; the sum keeps range-wide cells,
    # whose visiting order is the order its rows were always added in
    ncx, ncy, size, x0, y0, start, members = cell_grid(
        xy, sensing_range if fusion == 1 else sensing_range / SCAN_CELLS)
    reach = int(math.ceil(sensing_range / size))
    cell_x, cell_y = cell_positions(xy, members)
    three = lo.shape[0] == 3
    use_floor = three and fusion == 0 and floor2.shape[0] == nn[0]
    # squared ranges (m^2) beyond which a test on the squared offset is sure (its rounding is
    # ~1e-16 relative) and the hypot is needed only in between, where its exact value decides
    far = sensing_range * sensing_range * (1.0 + 1e-9)
    inner = sensing_range * sensing_range * (1.0 - 1e-9)
    nmac_lo, nmac_hi = nmac_radius * nmac_radius * (1.0 - 1e-9), nmac_radius * nmac_radius * (
        1.0 + 1e-9)
    rmax_lo, rmax_hi = rho_max * rho_max * (1.0 - 1e-9), rho_max * rho_max * (1.0 + 1e-9)
    grid_n, grid_m = (ncx, ncy, reach), (size, x0, y0)
    radii = (sensing_range, far, inner, nmac_radius, nmac_lo, nmac_hi, rho_max, rmax_lo,
             rmax_hi)
    if threads > 1 and n >= PARALLEL_MIN_AIRCRAFT:
        _advise_chunks(threads * CHUNKS_PER_THREAD, xy, heading, speed, q, lo, hi, sp, nn, per,
                       strides, q_term, fusion, floor2, floor3, use_floor, three, grid_n,
                       grid_m, start, members, cell_x, cell_y, radii, counts, n_close, fused,
                       adv, nearest, rows)
    else:
        _advise_ownships(0, n, xy, heading, speed, q, lo, hi, sp, nn, per, strides, q_term,
                         fusion, floor2, floor3, use_floor, three, grid_n, grid_m, start,
                         members, cell_x, cell_y, radii, counts, n_close, fused, adv, nearest,
                         rows)
    close = _close_pairs(xy, n_close, nmac_radius, ncx, ncy, size, x0, y0, start, members,
                         cell_x, cell_y)
    return counts, close, fused, adv, nearest, rows


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _advise_chunks(n_chunks, xy, heading, speed, q, lo, hi, sp, nn, per, strides, q_term,
                   fusion, floor2, floor3, use_floor, three, grid_n, grid_m, start, members,
                   cell_x, cell_y, radii, counts, n_close, fused, adv, nearest, rows):
    """`_advise_ownships` over n_chunks contiguous ranges of ownships, in parallel: each
    ownship's outputs depend on it alone, so they are the same whatever the threads."""
    n = xy.shape[0]
    for c in prange(n_chunks):
        _advise_ownships(c * n // n_chunks, (c + 1) * n // n_chunks, xy, heading, speed, q, lo,
                         hi, sp, nn, per, strides, q_term, fusion, floor2, floor3, use_floor,
                         three, grid_n, grid_m, start, members, cell_x, cell_y, radii, counts,
                         n_close, fused, adv, nearest, rows)


@njit(cache=True, nogil=True, error_model="numpy")
def _advise_ownships(first, last, xy, heading, speed, q, lo, hi, sp, nn, per, strides, q_term,
                     fusion, floor2, floor3, use_floor, three, grid_n, grid_m, start, members,
                     cell_x, cell_y, radii, counts, n_close, fused, adv, nearest, rows):
    """`airspace_advice`'s scan, lookup and fusion for ownships first..last - 1, written into
    their rows of the outputs (see there)."""
    n = xy.shape[0]
    ncx, ncy, reach = grid_n
    size, x0, y0 = grid_m
    sensing_range, far, inner, nmac_radius, nmac_lo, nmac_hi, rho_max, rmax_lo, rmax_hi = radii
    idx = np.empty(MAX_CORNERS, dtype=np.int64)
    w = np.empty(MAX_CORNERS)
    x = np.empty(5)
    # the sensed intruders of one ownship: index, squared range (m^2) and offset (m)
    cand_j = np.empty(n, dtype=np.int64)
    cand_d2 = np.empty(n)
    cand_dx = np.empty(n)
    cand_dy = np.empty(n)
    for i in range(first, last):
        xi, yi, hi_ = xy[i, 0], xy[i, 1], heading[i]
        cx = min(int((xi - x0) / size), ncx - 1)
        cy = min(int((yi - y0) / size), ncy - 1)
        nc = 0
        near = math.inf
        m = scan_candidates(xi, yi, cx, cy, reach, ncx, ncy, size, x0, y0, far, start, cell_x,
                            cell_y, cand_j, cand_dx, cand_dy, cand_d2)
        # the sensed intruders among them, in place and in the order found
        k = 0
        for p in range(m):
            j = members[cand_j[p]]
            if j == i:
                continue
            d2, dx, dy = cand_d2[p], cand_dx[p], cand_dy[p]
            if d2 > inner and math.hypot(dx, dy) > sensing_range:
                continue
            if d2 < nmac_hi and j > i and (d2 < nmac_lo or math.hypot(dx, dy) < nmac_radius):
                nc += 1
            near = min(near, d2)
            cand_j[k] = j
            cand_d2[k] = d2
            cand_dx[k] = dx
            cand_dy[k] = dy
            k += 1
        m = k
        counts[i] = m
        n_close[i] = nc
        if m == 0:
            continue
        # the nearest by its range (the hypot, first found on a tie) among the few whose
        # squared range is within rounding of the least
        k_near, best = -1, math.inf
        for t in range(m):
            if cand_d2[t] <= near * (1.0 + 1e-12):
                rho = math.hypot(cand_dx[t], cand_dy[t])
                if rho < best:
                    k_near, best = t, rho
        nearest[i] = cand_j[k_near]
        # the order the rows are fused in: the sum in the order found (its last bits depend
        # on it), the min from the nearest (the lowest row, most often), the closest alone
        n_rows = 1 if fusion == 2 else m
        f0 = f1 = f2 = f3 = f4 = f5 = top = 0.0
        for p in range(n_rows):
            if fusion == 1:
                t = p
            elif p == 0:
                t = k_near
            else:
                t = p - 1 if p - 1 < k_near else p
            j, d2, dx, dy = cand_j[t], cand_d2[t], cand_dx[t], cand_dy[t]
            if d2 > rmax_hi or (d2 > rmax_lo and math.hypot(dx, dy) > rho_max):
                a0, a1, a2 = q_term[0], q_term[1], q_term[2]
                a3, a4, a5 = q_term[3], q_term[4], q_term[5]
            elif three:
                psi = wrap_2pi_diff(heading[j] - hi_)
                if use_floor and p > 0:
                    # the cell of sqrt(d2) holds every node the hypot's bracket can use: the
                    # two differ by ~1e-16 relative, and where their floors differ the bracket
                    # snaps onto the node between (grid.SNAP, 1e-9 of a spacing)
                    r_lo = _floor_cell(math.sqrt(d2), lo[0], sp[0], nn[0], per[0])
                    p_lo = _floor_cell(psi, lo[2], sp[2], nn[2], per[2])
                    bound = floor2[r_lo, p_lo]
                    if bound - FLOOR_MARGIN * abs(bound) > top:
                        continue
                    theta = wrap_2pi_diff(math.atan2(dy, dx) - hi_)
                    bound = floor3[r_lo, _floor_cell(theta, lo[1], sp[1], nn[1], per[1]), p_lo]
                    if bound - FLOOR_MARGIN * abs(bound) > top:
                        continue
                else:
                    theta = wrap_2pi_diff(math.atan2(dy, dx) - hi_)
                a0, a1, a2, a3, a4, a5 = _interp3(q, math.hypot(dx, dy), theta, psi, lo, hi,
                                                  sp, nn, per, strides)
            else:
                x[0] = math.hypot(dx, dy)
                x[1] = wrap_2pi_diff(math.atan2(dy, dx) - hi_)
                x[2] = wrap_2pi_diff(heading[j] - hi_)
                x[3] = speed[i]
                x[4] = speed[j]
                k = corners(x, lo, hi, sp, nn, per, strides, idx, w)
                a0, a1, a2, a3, a4, a5 = corner_row(q, idx, w, k)
            rows[i] += 1
            f0, f1, f2, f3, f4, f5 = fuse_row(fusion, p == 0, f0, f1, f2, f3, f4, f5, a0, a1,
                                              a2, a3, a4, a5)
            top = max(f0, f1, f2, f3, f4, f5)
        fused[i, 0], fused[i, 1], fused[i, 2] = f0, f1, f2
        fused[i, 3], fused[i, 4], fused[i, 5] = f3, f4, f5
        adv[i] = argmax6(f0, f1, f2, f3, f4, f5)


@njit(cache=True, nogil=True, error_model="numpy")
def _close_pairs(xy, n_close, nmac_radius, ncx, ncy, size, x0, y0, start, members, cell_x,
                 cell_y):
    """The pairs (i, j), i < j, closer than nmac_radius (n_close[i] of them per i), by i, j
    (a radius of the grid's cells: the NMAC radius, or MVP's zone for its losses of
    separation); the cells are walked by `scan_candidates`, as the step's scan does."""
    n = n_close.shape[0]
    total = 0
    for i in range(n):
        total += n_close[i]
    out = np.empty((total, 2), dtype=np.int64)
    reach = int(math.ceil(nmac_radius / size))   # cells each side that can hold a pair
    # the hypot decides only within 1e-9 of the radius; the squared offset elsewhere
    r2_lo = nmac_radius * nmac_radius * (1.0 - 1e-9)
    r2_hi = nmac_radius * nmac_radius * (1.0 + 1e-9)
    cand_t = np.empty(n, dtype=np.int64)
    cand_x = np.empty(n)
    cand_y = np.empty(n)
    cand_d2 = np.empty(n)
    row = 0
    for i in range(n):
        if n_close[i] == 0:
            continue
        first = row
        xi, yi = xy[i, 0], xy[i, 1]
        cx = min(int((xi - x0) / size), ncx - 1)
        cy = min(int((yi - y0) / size), ncy - 1)
        m = scan_candidates(xi, yi, cx, cy, reach, ncx, ncy, size, x0, y0, r2_hi, start,
                            cell_x, cell_y, cand_t, cand_x, cand_y, cand_d2)
        for p in range(m):
            j = members[cand_t[p]]
            d2 = cand_d2[p]
            if j > i and d2 < r2_hi and (d2 < r2_lo
                                         or math.hypot(cand_x[p], cand_y[p]) < nmac_radius):
                if row == total:   # the count and this listing must test alike
                    raise RuntimeError("close pairs: more found than counted")
                out[row, 0] = i
                out[row, 1] = j
                row += 1
        # by j within i (a short insertion sort)
        for a in range(first + 1, row):
            v = out[a, 1]
            b = a - 1
            while b >= first and out[b, 1] > v:
                out[b + 1, 1] = out[b, 1]
                b -= 1
            out[b + 1, 1] = v
    return out
