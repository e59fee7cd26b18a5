"""One compiled kernel for the `mvp` CAS's whole airspace step (sense, detect, resolve, memory).

`mvp_step` does, per ownship and without materialising any pair array, what
`traffic.sense_pairs` (k-d tree) + `traffic.observe` + `MVP.detect` + `mvp_displacement` +
the per-ownship sums + the `past_cpa` memory update (`MVP._resolving`) do together, on the
uniform cell grid of `dac.table.kernels_airspace` (cells at least one sensing range wide, each
ownship visits the 3 x 3 cells around its own). Ownships are shared among numba's threads
(`sim.threads`) in contiguous ranges whose conflicts and memory entries are joined in range
order: every output is the same whatever the count.

Against the numpy reference (tests/test_kernels_mvp.py): the sensed pairs, counts, NMAC pairs
and conflict flags are the same; each intruder's relative position and velocity are rotated
into the ownship's body frame with the ownship's cos/sin heading (one cos/sin per aircraft)
where the reference goes through [rho, theta, psi] with numpy's arctan2 and SIMD cos/sin per
pair, so they agree to ~1e-12 relative, not bit for bit; the turn rates agree to 1e-9 rad/s
and the advisories exactly (a conflict flag within rounding of its threshold could differ;
none has in the tests' airspaces).

The `past_cpa` memory is a set of directed (own id << 31 | intruder id) keys with both
positions when last seen, sorted by key. An ownship's pairs in conflict are kept by the
resume test; its remembered pairs (a binary search finds its keys, an id table the
intruder) are kept when still sensed, flown by the same aircraft and passing it: one
look-up per remembered pair, not one per sensed pair. The kernel returns the kept entries
by ownship, each ownship's sorted by key: sorted throughout where the ids increase with the
index, as the airspace's do (else the caller sorts them).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from dac.core.geometry import TWO_PI
from dac.table.kernels import wrap_2pi_diff
from dac.table.kernels_airspace import (
    CHUNKS_PER_THREAD,
    PARALLEL_MIN_AIRCRAFT,
    _close_pairs,
    cell_grid,
    cell_positions,
    scan_candidates,
)

# resume rules, in the order of dac.cas.mvp.RESUMES
PAST_CPA, ROUTE_CLEAR, NO_CONFLICT = 0, 1, 2
ID_MASK = (1 << 31) - 1   # a memory key's intruder id (its low 31 bits)

# conflicts (and memory entries beyond its share) each ownship range of a parallel step holds
CHUNK_SLOTS = 256


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _conflict(dx, dy, ux, uy, radius, lookahead):
    """(t_cpa s, cpa x, cpa y, d_cpa m, in conflict) of one pair: `mvp.closest_approach` +
    `mvp.in_conflict` (d_cpa is 0.0 for a miss surely outside the zone: no hypot taken)."""
    uu = ux * ux + uy * uy
    moving = uu > 1e-12
    t_cpa = -(dx * ux + dy * uy) / uu if moving else 0.0
    cx = dx + ux * t_cpa
    cy = dy + uy * t_cpa
    if cx * cx + cy * cy > radius * radius * (1.0 + 1e-9):
        return t_cpa, cx, cy, 0.0, False
    d_cpa = math.hypot(cx, cy)
    if not d_cpa < radius:
        return t_cpa, cx, cy, d_cpa, False
    half = math.sqrt(max(radius * radius - d_cpa * d_cpa, 0.0)) / math.sqrt(uu) \
        if moving else math.inf
    return t_cpa, cx, cy, d_cpa, (t_cpa - half <= lookahead) and (t_cpa + half > 0.0)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _push(dx, dy, rho, t_cpa, cx, cy, d_cpa, r, headon_dcpa, tcpa_floor):
    """(dvx, dvy) m/s: the MVP change of the ownship's velocity for one pair in conflict
    (`mvp.mvp_displacement`), r the enlarged zone radius."""
    dabs = d_cpa
    intrusion = r - dabs
    if dabs <= headon_dcpa:
        dabs = headon_dcpa
        los = max(rho, 1e-9)
        cx = dy / los * headon_dcpa
        cy = -dx / los * headon_dcpa
    t = max(abs(t_cpa), tcpa_floor)
    if r < rho and dabs < rho:
        erratum = math.cos(math.asin(min(max(r / rho, -1.0), 1.0))
                           - math.asin(min(max(dabs / rho, -1.0), 1.0)))
        push = r / erratum - dabs
    else:
        push = intrusion
    k = -(push / (t * dabs))
    return k * cx, k * cy


@njit(cache=True, nogil=True, error_model="numpy")
def _lower(keys, key, lo, hi):
    """The first index in lo..hi of the sorted `keys` whose key is >= `key` (hi: none)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _own_keys(keys, own, after=-1):
    """(lo, hi): the sorted `keys` of ownship id `own` (its id in the high bits) are
    keys[lo:hi]. `after` >= 0: no key before it is own's or beyond (the previous ownship's
    hi, ids increasing): found by walking from there, not by two binary searches."""
    m = keys.shape[0]
    first, last = own << 31, (own + 1) << 31
    if after < 0:
        lo = _lower(keys, first, 0, m)
        return lo, _lower(keys, last, lo, m)
    lo = after
    while lo < m and keys[lo] < first:
        lo += 1
    hi = lo
    while hi < m and keys[hi] < last:
        hi += 1
    return lo, hi


@njit(cache=True, nogil=True, error_model="numpy")
def _find(keys, key, lo=0, hi=-1):
    """Index of `key` in the sorted `keys` (searched within lo..hi, hi -1: the end), -1 if
    absent."""
    hi = keys.shape[0] if hi < 0 else hi
    k = _lower(keys, key, lo, hi)
    return k if k < hi and keys[k] == key else -1


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _within(d2, wx, wy, r, r2_lo, r2_hi):
    """hypot(wx, wy) < r, from the squared offset d2 where it is sure (d2 below r2_lo or
    above r2_hi: r^2 (1 -+ 1e-9), far beyond either's rounding) and from the hypot between."""
    return d2 < r2_lo or (d2 < r2_hi and math.hypot(wx, wy) < r)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _body_frame(wx, wy, vj, cos_j, sin_j, ch, sh):
    """(dx, dy, vjx, vjy): an intruder's offset (wx, wy) m and velocity (speed vj m/s, heading
    cos/sin) in the ownship's body frame (x ahead; its heading's cos/sin ch, sh)."""
    return (wx * ch + wy * sh, -wx * sh + wy * ch, vj * (cos_j * ch + sin_j * sh),
            vj * (sin_j * ch - cos_j * sh))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _hit(dx, dy, ux, uy, d2, radius, lookahead, zone2_hi):
    """The pair is in conflict (`_conflict`). One diverging (d.u >= 0: t_cpa <= 0) and outside
    the zone now (d2, the squared range, beyond zone2_hi: the squared radius plus 1e-9) has
    had its intrusion, if any, end: t_out < 0 by at least ~1e-10 of the radius over |u|,
    against _conflict's rounding of ~1e-12 at worst (a past d_cpa at the radius): no division
    for it."""
    return (dx * ux + dy * uy < 0.0 or d2 < zone2_hi) and \
        _conflict(dx, dy, ux, uy, radius, lookahead)[4]


@njit(cache=True, nogil=True, error_model="numpy")
def _keeps(dot, d2, wx, wy, dpsi, radius, zone2, r_big, big2, bounce):
    """past_cpa keeps a remembered pair while not past CPA (d.u < 0), in a loss of separation
    or bouncing (headings within `bounce`, dpsi their difference, rad, closer than r_big)."""
    if dot < 0.0 or _within(d2, wx, wy, radius, zone2[0], zone2[1]):
        return True
    if not _within(d2, wx, wy, r_big, big2[0], big2[1]):
        return False
    psi = wrap_2pi_diff(dpsi)
    return abs((psi + math.pi) % TWO_PI - math.pi) < bounce


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _moved_at_most(ax, ay, tol, tol2):
    """hypot(ax, ay) <= tol (m), from the squared offset where it is sure (tol2: tol^2 (1 -+
    1e-9)) and from the hypot between."""
    a2 = ax * ax + ay * ay
    return a2 < tol2[0] or (a2 <= tol2[1] and math.hypot(abs(ax), abs(ay)) <= tol)


@njit(cache=True, nogil=True, error_model="numpy")
def _grown(keys, kxy):
    """The memory buffers (keys, positions) copied into twice their room."""
    k = keys.shape[0]
    k2 = np.empty(2 * k + 1, dtype=np.int64)
    x2 = np.empty((2 * k + 1, 4))
    k2[:k] = keys
    x2[:k] = kxy
    return k2, x2


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _put_entry(keys, kxy, k, key, xi, yi, xj, yj):
    """Write memory entry k: its key and both positions, m."""
    keys[k] = key
    kxy[k, 0], kxy[k, 1], kxy[k, 2], kxy[k, 3] = xi, yi, xj, yj


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sort_entries(keys, kxy, lo, hi):
    """Sort the memory entries lo..hi - 1 (one ownship's few) by key, in place (insertion)."""
    for a in range(lo + 1, hi):
        key = keys[a]
        x0, x1, x2, x3 = kxy[a, 0], kxy[a, 1], kxy[a, 2], kxy[a, 3]
        b = a
        while b > lo and keys[b - 1] > key:
            keys[b] = keys[b - 1]
            kxy[b, 0], kxy[b, 1], kxy[b, 2], kxy[b, 3] = \
                kxy[b - 1, 0], kxy[b - 1, 1], kxy[b - 1, 2], kxy[b - 1, 3]
            b -= 1
        keys[b] = key
        kxy[b, 0], kxy[b, 1], kxy[b, 2], kxy[b, 3] = x0, x1, x2, x3


@njit(cache=True, nogil=True, error_model="numpy")
def advisories(turn, active, hold, dt, max_turn, turn_rates, quantised, coc):
    """`MVP._advisories` after its arctan2, compiled, bit for bit: (advisory (n,) int,
    turn rate (n,) rad/s, NaN where COC) from the turn (n,) rad towards each aircraft's
    new velocity, `active` (in a conflict) and `hold` (the resume rule keeps the heading)."""
    n = turn.shape[0]
    advisory = np.empty(n, dtype=np.int64)
    rate = np.empty(n)
    for i in range(n):
        r = turn[i] / dt
        if r < -max_turn:        # np.clip; a NaN passes through
            r = -max_turn
        elif r > max_turn:
            r = max_turn
        keep = hold[i] and not active[i]
        if keep:
            r = 0.0
        best = 0                 # np.argmin: the first of equals (0 for a NaN rate)
        best_d = abs(r - turn_rates[0])
        for k in range(1, turn_rates.shape[0]):
            d = abs(r - turn_rates[k])
            if d < best_d:
                best, best_d = k, d
        if quantised:
            r = turn_rates[best]
        if active[i] or keep:
            advisory[i] = best
            rate[i] = r
        else:
            advisory[i] = coc
            rate[i] = np.nan
    return advisory, rate


@njit(cache=True, nogil=True, error_model="numpy")
def _id_index(ids):
    """(lowest id, table, sorted ids, their indices, increasing): an aircraft's index by its
    id. The table (index of id lo + k at k, -1: none) is built when the ids span at most
    16 n + 1024, as the airspace's do; else it is empty and a binary search in the sorted ids
    finds it. `increasing`: the ids increase with the index (the airspace's do)."""
    n = ids.shape[0]
    lo = hi = ids[0] if n else 0
    increasing = True
    for i in range(n):
        lo = min(lo, ids[i])
        hi = max(hi, ids[i])
        if i and ids[i] <= ids[i - 1]:
            increasing = False
    if hi - lo <= 16 * n + 1024:
        table = np.full(hi - lo + 1, -1, dtype=np.int64)
        for i in range(n):
            table[ids[i] - lo] = i
        e = np.empty(0, dtype=np.int64)
        return lo, table, e, e, increasing
    order = np.argsort(ids, kind="mergesort")
    return lo, np.empty(0, dtype=np.int64), ids[order], order, increasing


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _index_of(id_, id_index):
    """The index of the aircraft with id `id_` (-1: none) from `_id_index`'s tuple."""
    lo, table, sorted_ids, order, _ = id_index
    if table.shape[0]:
        k = id_ - lo
        return table[k] if 0 <= k < table.shape[0] else -1
    s = _find(sorted_ids, id_)
    return order[s] if s >= 0 else -1


@njit(cache=True, nogil=True, error_model="numpy")
def mvp_step(xy, heading, speed, ids, dest_off, sensing_range, nmac_radius, radius,
             lookahead, factor, headon_dcpa, tcpa_floor, resume, bounce, step_tol,
             mem_keys, mem_xy, threads, conf_hint=0, slots=CHUNK_SLOTS):
    """One step of the `mvp` CAS over all n aircraft, on `threads` threads (numba's; 1: this
    one alone; the same outputs whatever the count; `conf_hint`, the conflicts expected (the
    last step's), and `slots` size the parallel step's buffers: see `_mvp_chunks`).

    xy (n, 2) m, heading (n,) rad, speed (n,) m/s, ids (n,) persistent ids, dest_off (n,) rad
    (route_clear: the destination's bearing minus the heading; else unused). radius: the
    protected zone, m; lookahead s; factor: resolution factor; resume: PAST_CPA, ROUTE_CLEAR
    or NO_CONFLICT; bounce rad; step_tol m: how far a remembered aircraft may have moved;
    mem_keys (m,) sorted, mem_xy (m, 4): the past_cpa memory.

    Returns counts (n,), close (k, 2) pairs i < j closer than nmac_radius by i then j,
    nearest (n,) (-1: none), dv (n, 2) summed MVP displacement of the conflicts, active (n,)
    (in a conflict), hold (n,) (resume rule says keep the heading, before `~active`),
    new keys / positions of the memory (past_cpa), conflicts (c, 2) directed pairs in
    conflict, los (l, 2) pairs i < j closer than `radius`.
    """
    n = xy.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    n_close = np.zeros(n, dtype=np.int64)
    n_los = np.zeros(n, dtype=np.int64)
    nearest = np.full(n, -1, dtype=np.int64)
    dv = np.zeros((n, 2))
    active = np.zeros(n, dtype=np.bool_)
    hold = np.zeros(n, dtype=np.bool_)
    if n == 0:
        e = np.empty((0, 2), dtype=np.int64)
        return (counts, e, nearest, dv, active, hold, np.empty(0, dtype=np.int64),
                np.empty((0, 4)), e, e)
    cos_h = np.cos(heading)
    sin_h = np.sin(heading)
    id_index = _id_index(ids)
    ncx, ncy, size, x0, y0, start, members = cell_grid(xy, sensing_range)
    cell_x, cell_y = cell_positions(xy, members)   # the scan reads them contiguously
    grid = (ncx, ncy, size, x0, y0)
    zone = (sensing_range, nmac_radius, radius, lookahead, factor, headon_dcpa, tcpa_floor,
            bounce, step_tol)
    outs = (counts, n_close, n_los, nearest, dv, active, hold)
    if threads > 1 and n >= PARALLEL_MIN_AIRCRAFT:
        conf, keys_out, xy_out = _mvp_chunks(threads * CHUNKS_PER_THREAD, xy, heading, speed,
                                             ids, id_index, dest_off, cos_h, sin_h, grid,
                                             start, members, cell_x, cell_y, zone, resume,
                                             mem_keys, mem_xy, outs, conf_hint, slots)
    else:
        conf, n_conf, keys_out, xy_out, n_kept = _mvp_ownships(
            0, n, xy, heading, speed, ids, id_index, dest_off, cos_h, sin_h, grid, start,
            members, cell_x, cell_y, zone, resume, mem_keys, mem_xy, outs,
            np.empty((64, 2), dtype=np.int64),
            np.empty(2 * mem_keys.shape[0] + 64, dtype=np.int64),
            np.empty((2 * mem_keys.shape[0] + 64, 4)))
        conf, keys_out, xy_out = conf[:n_conf], keys_out[:n_kept], xy_out[:n_kept]
    close = _close_pairs(xy, n_close, nmac_radius, ncx, ncy, size, x0, y0, start, members,
                         cell_x, cell_y)
    los = _close_pairs(xy, n_los, radius, ncx, ncy, size, x0, y0, start, members, cell_x,
                       cell_y)
    return counts, close, nearest, dv, active, hold, keys_out, xy_out, conf, los


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _mvp_chunks(n_chunks, xy, heading, speed, ids, id_index, dest_off, cos_h, sin_h, grid,
                start, members, cell_x, cell_y, zone, resume, mem_keys, mem_xy, outs,
                conf_hint, slots):
    """`_mvp_ownships` over n_chunks contiguous ranges of ownships in parallel: (conflicts,
    memory keys, their positions) in the order one thread would find them. Each range
    writes into its own slots (four times its share of `conf_hint` conflicts and of the old
    memory's entries, plus `slots` of each; the conflicts crowd into the gridlocked ranges); a
    range that finds more than they hold is flown again on this thread alone, into buffers
    that grow."""
    n = xy.shape[0]
    cap_conf = 4 * conf_hint // n_chunks + slots
    cap_kept = 4 * mem_keys.shape[0] // n_chunks + slots
    conf_all = np.empty((n_chunks, cap_conf, 2), dtype=np.int64)
    keys_all = np.empty((n_chunks, cap_kept), dtype=np.int64)
    xy_all = np.empty((n_chunks, cap_kept, 4))
    n_conf = np.zeros(n_chunks, dtype=np.int64)
    n_kept = np.zeros(n_chunks, dtype=np.int64)
    for c in prange(n_chunks):
        _, n_conf[c], _, _, n_kept[c] = _mvp_ownships(
            c * n // n_chunks, (c + 1) * n // n_chunks, xy, heading, speed, ids, id_index,
            dest_off, cos_h, sin_h, grid, start, members, cell_x, cell_y, zone, resume,
            mem_keys, mem_xy, outs, conf_all[c], keys_all[c], xy_all[c])
    conf = np.empty((n_conf.sum(), 2), dtype=np.int64)
    keys_out = np.empty(n_kept.sum(), dtype=np.int64)
    xy_out = np.empty((n_kept.sum(), 4))
    a = b = 0
    for c in range(n_chunks):
        if n_conf[c] > cap_conf or n_kept[c] > cap_kept:
            cf, _, ko, xo, _ = _mvp_ownships(
                c * n // n_chunks, (c + 1) * n // n_chunks, xy, heading, speed, ids,
                id_index, dest_off, cos_h, sin_h, grid, start, members, cell_x, cell_y, zone,
                resume, mem_keys, mem_xy, outs, np.empty((2 * cap_conf, 2), dtype=np.int64),
                np.empty(2 * cap_kept, dtype=np.int64), np.empty((2 * cap_kept, 4)))
        else:
            cf, ko, xo = conf_all[c], keys_all[c], xy_all[c]
        conf[a:a + n_conf[c]] = cf[:n_conf[c]]
        keys_out[b:b + n_kept[c]] = ko[:n_kept[c]]
        xy_out[b:b + n_kept[c]] = xo[:n_kept[c]]
        a += n_conf[c]
        b += n_kept[c]
    return conf, keys_out, xy_out


@njit(cache=True, nogil=True, error_model="numpy")
def _mvp_ownships(first, last, xy, heading, speed, ids, id_index, dest_off, cos_h, sin_h,
                  grid, start, members, cell_x, cell_y, zone, resume, mem_keys, mem_xy, outs,
                  conf, keys_out, xy_out):
    """`mvp_step`'s scan, detection, resolution and memory for ownships first..last - 1:
    their rows of `outs` (counts, n_close, n_los, nearest, dv, active, hold) written, their
    conflicts and kept memory entries appended to `conf` and `keys_out` / `xy_out` (which
    grow when full): (conf, conflicts, keys_out, xy_out, entries kept)."""
    ncx, ncy, size, x0, y0 = grid
    sensing_range, nmac_radius, radius, lookahead, factor, headon_dcpa, tcpa_floor, bounce, \
        step_tol = zone
    counts, n_close, n_los, nearest, dv, active, hold = outs
    far = sensing_range * sensing_range * (1.0 + 1e-9)
    inner = sensing_range * sensing_range * (1.0 - 1e-9)
    r_big = radius * factor
    nmac2 = (nmac_radius * nmac_radius * (1.0 - 1e-9), nmac_radius * nmac_radius * (1.0 + 1e-9))
    zone2 = (radius * radius * (1.0 - 1e-9), radius * radius * (1.0 + 1e-9))
    big2 = (r_big * r_big * (1.0 - 1e-9), r_big * r_big * (1.0 + 1e-9))
    close2 = max(nmac2[1], zone2[1])   # beyond this squared range no pair is NMAC or LoS
    tol2 = (step_tol * step_tol * (1.0 - 1e-9), step_tol * step_tol * (1.0 + 1e-9))
    n_conf = n_kept = 0
    # the candidates of one ownship within `far`, in the order found: index into the cell
    # order, offset (m) and squared range (m^2)
    n = xy.shape[0]
    cand_t = np.empty(n, dtype=np.int64)
    cand_x = np.empty(n)
    cand_y = np.empty(n)
    cand_d2 = np.empty(n)
    # the candidates in conflict
    hit_p = np.empty(n, dtype=np.int64)
    hit_by = np.full(n, -1, dtype=np.int64)   # the last ownship each aircraft conflicted with
    increasing = id_index[4]
    mem_next = -1   # increasing ids: where the next ownship's keys may start (-1: search)
    for i in range(first, last):
        xi, yi, hi_, vo = xy[i, 0], xy[i, 1], heading[i], speed[i]
        n_close[i] = n_los[i] = 0
        nearest[i] = -1
        active[i] = hold[i] = False
        ch, sh = cos_h[i], sin_h[i]
        if resume == ROUTE_CLEAR:
            co, so = math.cos(dest_off[i]), math.sin(dest_off[i])
        cx = min(int((xi - x0) / size), ncx - 1)
        cy = min(int((yi - y0) / size), ncy - 1)
        # pass 1: the candidates of the 3 x 3 cells within `far`, branch-free
        m = scan_candidates(xi, yi, cx, cy, 1, ncx, ncy, size, x0, y0, far, start, cell_x,
                            cell_y, cand_t, cand_x, cand_y, cand_d2)
        # pass 2: the sensed intruders in the order found. A range test on the squared range
        # is sure but within 1e-9 of a radius, where the hypot decides (it is taken there,
        # for the nearest's candidates and for a pair in conflict only). The pairs in
        # conflict are only listed here (hit_p) and handled after it, in the same order: the
        # loop stays small enough to compile tight
        c = 0
        near = near_d2 = math.inf
        n_hit = 0
        for p in range(m):
            t = cand_t[p]
            j = members[t]
            if j == i:
                continue
            wx, wy, d2 = cand_x[p], cand_y[p], cand_d2[p]
            if d2 > inner and math.hypot(wx, wy) > sensing_range:
                continue
            c += 1
            # the hypot of a squared range over 1 + 1e-12 times the nearest's is surely not
            # below the nearest's hypot
            if d2 <= near_d2 * (1.0 + 1e-12):
                rho = math.hypot(wx, wy)
                if rho < near:
                    near, near_d2 = rho, d2
                    nearest[i] = j
            # the NMAC and loss-of-separation pairs, i < j: the rare range test first
            if d2 < close2 and j > i:
                if _within(d2, wx, wy, nmac_radius, nmac2[0], nmac2[1]):
                    n_close[i] += 1
                if _within(d2, wx, wy, radius, zone2[0], zone2[1]):
                    n_los[i] += 1
            dx, dy, vjx, vjy = _body_frame(wx, wy, speed[j], cos_h[j], sin_h[j], ch, sh)
            if _hit(dx, dy, vjx - vo, vjy, d2, radius, lookahead, zone2[1]):
                hit_p[n_hit] = p
                n_hit += 1
            if resume == ROUTE_CLEAR:
                if not hold[i]:
                    hold[i] = _conflict(dx, dy, vjx - vo * co, vjy - vo * so, radius,
                                        lookahead)[4]
        # the pairs in conflict: MVP's push, summed in the order found; past_cpa keeps each
        # while not past CPA, in a loss of separation, or bouncing (BlueSky)
        sx = sy = 0.0
        first_kept = n_kept
        for q in range(n_hit):
            p = hit_p[q]
            j = members[cand_t[p]]
            hit_by[j] = i
            wx, wy, d2 = cand_x[p], cand_y[p], cand_d2[p]
            dx, dy, vjx, vjy = _body_frame(wx, wy, speed[j], cos_h[j], sin_h[j], ch, sh)
            ux, uy = vjx - vo, vjy
            t_cpa, px, py, d_cpa, _ = _conflict(dx, dy, ux, uy, radius, lookahead)
            active[i] = True
            ax, ay = _push(dx, dy, math.hypot(wx, wy), t_cpa, px, py, d_cpa, r_big,
                           headon_dcpa, tcpa_floor)
            sx += ax
            sy += ay
            if n_conf == conf.shape[0]:
                grown = np.empty((2 * n_conf, 2), dtype=np.int64)
                grown[:n_conf] = conf
                conf = grown
            conf[n_conf, 0] = i
            conf[n_conf, 1] = j
            n_conf += 1
            if resume == PAST_CPA and _keeps(dx * ux + dy * uy, d2, wx, wy, heading[j] - hi_,
                                             radius, zone2, r_big, big2, bounce):
                hold[i] = True
                if n_kept == keys_out.shape[0]:
                    keys_out, xy_out = _grown(keys_out, xy_out)
                _put_entry(keys_out, xy_out, n_kept, (ids[i] << 31) | ids[j], xi, yi, xy[j, 0],
                           xy[j, 1])
                n_kept += 1
        # past_cpa: the ownship's remembered pairs (its keys share its id's high bits) not in
        # conflict (a sensed pair not marked in hit_by is not: pass 2 tested the same
        # numbers), kept when still sensed, flown by the same aircraft (each moved at most
        # `step_tol`) and passing the same test
        if resume == PAST_CPA and mem_keys.shape[0]:
            own_lo, own_hi = _own_keys(mem_keys, ids[i], mem_next if increasing else -1)
            mem_next = own_hi
            for k in range(own_lo, own_hi):
                j = _index_of(mem_keys[k] & ID_MASK, id_index)
                if j < 0 or hit_by[j] == i:
                    continue                     # landed, or in conflict: kept or not above
                wx, wy = xy[j, 0] - xi, xy[j, 1] - yi
                d2 = wx * wx + wy * wy
                if d2 > far or (d2 > inner and math.hypot(wx, wy) > sensing_range):
                    continue                     # no longer sensed
                if not (_moved_at_most(xi - mem_xy[k, 0], yi - mem_xy[k, 1], step_tol, tol2)
                        and _moved_at_most(xy[j, 0] - mem_xy[k, 2], xy[j, 1] - mem_xy[k, 3],
                                           step_tol, tol2)):
                    continue
                dx, dy, vjx, vjy = _body_frame(wx, wy, speed[j], cos_h[j], sin_h[j], ch, sh)
                ux, uy = vjx - vo, vjy
                if _keeps(dx * ux + dy * uy, d2, wx, wy, heading[j] - hi_, radius, zone2,
                          r_big, big2, bounce):
                    hold[i] = True
                    if n_kept == keys_out.shape[0]:
                        keys_out, xy_out = _grown(keys_out, xy_out)
                    _put_entry(keys_out, xy_out, n_kept, mem_keys[k], xi, yi, xy[j, 0],
                               xy[j, 1])
                    n_kept += 1
        _sort_entries(keys_out, xy_out, first_kept, n_kept)
        counts[i] = c
        dv[i, 0], dv[i, 1] = sx, sy
    return conf, n_conf, keys_out, xy_out, n_kept
