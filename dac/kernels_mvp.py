"""One compiled kernel for the `mvp` CAS's whole airspace step (sense, detect, resolve, memory).

`mvp_step` does, per ownship and without materialising any pair array, what
`traffic.sense_pairs` (k-d tree) + `traffic.observe` + `MVP.detect` + `mvp_displacement` +
the per-ownship sums + the `past_cpa` memory update (`MVP._resolving`) do together, on the
uniform cell grid of `dac.kernels_airspace` (cells at least one sensing range wide, each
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
positions when last seen, sorted by key (a binary search per sensed pair finds a pair's
entry); the kernel returns the kept entries in visiting order, the caller sorts them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from dac.geometry import TWO_PI
from dac.kernels import wrap_2pi_diff
from dac.kernels_airspace import (
    CHUNKS_PER_THREAD,
    PARALLEL_MIN_AIRCRAFT,
    _close_pairs,
    cell_grid,
    cell_positions,
    scan_candidates,
)

# resume rules, in the order of dac.mvp.RESUMES
PAST_CPA, ROUTE_CLEAR, NO_CONFLICT = 0, 1, 2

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
    ncx, ncy, size, x0, y0, start, members = cell_grid(xy, sensing_range)
    cell_x, cell_y = cell_positions(xy, members)   # the scan reads them contiguously
    grid = (ncx, ncy, size, x0, y0)
    zone = (sensing_range, nmac_radius, radius, lookahead, factor, headon_dcpa, tcpa_floor,
            bounce, step_tol)
    outs = (counts, n_close, n_los, nearest, dv, active, hold)
    if threads > 1 and n >= PARALLEL_MIN_AIRCRAFT:
        conf, keys_out, xy_out = _mvp_chunks(threads * CHUNKS_PER_THREAD, xy, heading, speed,
                                             ids, dest_off, cos_h, sin_h, grid, start, members,
                                             cell_x, cell_y, zone, resume, mem_keys, mem_xy,
                                             outs, conf_hint, slots)
    else:
        conf, n_conf, keys_out, xy_out, n_kept = _mvp_ownships(
            0, n, xy, heading, speed, ids, dest_off, cos_h, sin_h, grid, start, members, cell_x,
            cell_y, zone, resume, mem_keys, mem_xy, outs, np.empty((64, 2), dtype=np.int64),
            np.empty(2 * mem_keys.shape[0] + 64, dtype=np.int64),
            np.empty((2 * mem_keys.shape[0] + 64, 4)))
        conf, keys_out, xy_out = conf[:n_conf], keys_out[:n_kept], xy_out[:n_kept]
    close = _close_pairs(xy, n_close, nmac_radius, ncx, ncy, size, x0, y0, start, members)
    los = _close_pairs(xy, n_los, radius, ncx, ncy, size, x0, y0, start, members)
    return counts, close, nearest, dv, active, hold, keys_out, xy_out, conf, los


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _mvp_chunks(n_chunks, xy, heading, speed, ids, dest_off, cos_h, sin_h, grid, start,
                members, cell_x, cell_y, zone, resume, mem_keys, mem_xy, outs, conf_hint,
                slots):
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
            c * n // n_chunks, (c + 1) * n // n_chunks, xy, heading, speed, ids, dest_off,
            cos_h, sin_h, grid, start, members, cell_x, cell_y, zone, resume, mem_keys, mem_xy,
            outs, conf_all[c], keys_all[c], xy_all[c])
    conf = np.empty((n_conf.sum(), 2), dtype=np.int64)
    keys_out = np.empty(n_kept.sum(), dtype=np.int64)
    xy_out = np.empty((n_kept.sum(), 4))
    a = b = 0
    for c in range(n_chunks):
        if n_conf[c] > cap_conf or n_kept[c] > cap_kept:
            cf, _, ko, xo, _ = _mvp_ownships(
                c * n // n_chunks, (c + 1) * n // n_chunks, xy, heading, speed, ids, dest_off,
                cos_h, sin_h, grid, start, members, cell_x, cell_y, zone, resume, mem_keys,
                mem_xy, outs, np.empty((2 * cap_conf, 2), dtype=np.int64),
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
def _mvp_ownships(first, last, xy, heading, speed, ids, dest_off, cos_h, sin_h, grid, start,
                  members, cell_x, cell_y, zone, resume, mem_keys, mem_xy, outs, conf,
                  keys_out, xy_out):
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
    n_conf = n_kept = 0
    # the candidates of one ownship within `far`, in the order found: index into the cell
    # order, offset (m) and squared range (m^2)
    n = xy.shape[0]
    cand_t = np.empty(n, dtype=np.int64)
    cand_x = np.empty(n)
    cand_y = np.empty(n)
    cand_d2 = np.empty(n)
    # the candidates in conflict, and those the memory may keep (-1 - p: also in conflict)
    hit_p = np.empty(n, dtype=np.int64)
    keep_p = np.empty(n, dtype=np.int64)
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
        # conflict and those the memory may keep are only listed here (hit_p, keep_p) and
        # handled after it, in the same order: the loop stays small enough to compile tight
        # (with the memory's code inside it, a step cost 1.5 ms more even where it never ran)
        c = 0
        near = near_d2 = math.inf
        n_hit = n_keep = 0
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
            # body frame of the ownship (x ahead): position and velocity of j
            dx = wx * ch + wy * sh
            dy = -wx * sh + wy * ch
            vj = speed[j]
            vjx = vj * (cos_h[j] * ch + sin_h[j] * sh)
            vjy = vj * (sin_h[j] * ch - cos_h[j] * sh)
            ux = vjx - vo
            uy = vjy
            hit = _conflict(dx, dy, ux, uy, radius, lookahead)[4]
            if hit:
                hit_p[n_hit] = p
                n_hit += 1
            if resume == ROUTE_CLEAR:
                if not hold[i]:
                    hold[i] = _conflict(dx, dy, vjx - vo * co, vjy - vo * so, radius,
                                        lookahead)[4]
            elif resume == PAST_CPA:
                # BlueSky keeps a pair while not past CPA, in a loss of separation, or
                # bouncing; tested first: a pair that fails it needs no look-up
                keep = dx * ux + dy * uy < 0.0 or _within(d2, wx, wy, radius, zone2[0],
                                                           zone2[1])
                if not keep and _within(d2, wx, wy, r_big, big2[0], big2[1]):
                    psi = wrap_2pi_diff(heading[j] - hi_)
                    keep = abs((psi + math.pi) % TWO_PI - math.pi) < bounce
                if keep:
                    keep_p[n_keep] = p if not hit else -1 - p
                    n_keep += 1
        # the pairs in conflict: MVP's push, summed in the order found
        sx = sy = 0.0
        for q in range(n_hit):
            p = hit_p[q]
            j = members[cand_t[p]]
            wx, wy = cand_x[p], cand_y[p]
            dx = wx * ch + wy * sh
            dy = -wx * sh + wy * ch
            vj = speed[j]
            ux = vj * (cos_h[j] * ch + sin_h[j] * sh) - vo
            uy = vj * (sin_h[j] * ch - cos_h[j] * sh)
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
        # the pairs the memory keeps (past_cpa): in conflict, or remembered and flown by the
        # same aircraft; the ownship's keys share its id's high bits
        own_lo = own_hi = -1
        for q in range(n_keep):
            hit = keep_p[q] < 0
            p = -1 - keep_p[q] if hit else keep_p[q]
            j = members[cand_t[p]]
            key = (ids[i] << 31) | ids[j]
            if not hit:
                if own_lo < 0:
                    own_lo = _lower(mem_keys, ids[i] << 31, 0, mem_keys.shape[0])
                    own_hi = _lower(mem_keys, (ids[i] + 1) << 31, own_lo, mem_keys.shape[0])
                k = _find(mem_keys, key, own_lo, own_hi)
                if k < 0 or not (
                        math.hypot(abs(xi - mem_xy[k, 0]), abs(yi - mem_xy[k, 1])) <= step_tol
                        and math.hypot(abs(xy[j, 0] - mem_xy[k, 2]),
                                       abs(xy[j, 1] - mem_xy[k, 3])) <= step_tol):
                    continue
            hold[i] = True
            if n_kept == keys_out.shape[0]:
                k2 = np.empty(2 * n_kept, dtype=np.int64)
                x2 = np.empty((2 * n_kept, 4))
                k2[:n_kept] = keys_out
                x2[:n_kept] = xy_out
                keys_out, xy_out = k2, x2
            keys_out[n_kept] = key
            xy_out[n_kept, 0], xy_out[n_kept, 1] = xi, yi
            xy_out[n_kept, 2], xy_out[n_kept, 3] = xy[j, 0], xy[j, 1]
            n_kept += 1
        counts[i] = c
        dv[i, 0], dv[i, 1] = sx, sy
    return conf, n_conf, keys_out, xy_out, n_kept
