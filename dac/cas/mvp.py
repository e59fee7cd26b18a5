"""Geometric conflict detection and Modified Voltage Potential resolution (the `mvp` CAS).

The baseline practitioners fly in dense unmanned traffic (Hoekstra, Ruigrok, van Gent 2002;
Hoekstra & Ellerbroek 2016; the default resolver of the BlueSky ATM simulator):

- detection, state based: every sensed pair is projected along straight lines from its
  current relative position d and velocity u; the time of closest point of approach is
  t_cpa = -d.u / |u|^2 and the distance there d_cpa = |d + u t_cpa|. The pair is in conflict
  when d_cpa is below the protected-zone radius R and the projected intrusion
  [t_in, t_out] = t_cpa -/+ sqrt(R^2 - d_cpa^2) / |u| starts within the look-ahead time and
  has not ended (t_in <= T, t_out > 0), BlueSky's `statebased.py` rule;
- resolution, MVP: each conflict displaces the ownship's velocity away from the intruder's
  position at CPA by the intrusion (R f - d_cpa, f the resolution factor) spread over |t_cpa|
  (with BlueSky's correction for an intruder outside the zone, and its perpendicular fallback
  for a head-on d_cpa ~ 0); the displacements of all the ownship's conflicts are summed.
  Our traffic flies at constant speed, so the new velocity gives a heading only: the turn
  rate that reaches it in one step, limited to the advisories' largest rate.
- no conflict: COC (resume to the destination), by one of three rules (`resume`):
  `past_cpa` is BlueSky's (`resolution.py` `resumenav`): an aircraft keeps its heading
  (MAINTAIN) while any pair it has been in conflict with is still converging (d.u < 0), in a
  loss of separation, or "bouncing" (headings within `bounce_deg`, closer than the enlarged
  zone); this needs memory of the pairs, keyed by the persistent aircraft ids and dropped
  when a pair is no longer sensed or either aircraft moved farther than one step's flight
  (a new encounter, as between the calls of the alerts and slices experiments);
  `route_clear` (memoryless) resumes only when the direct heading to the destination is
  conflict free; `no_conflict` resumes at once.

Everything is computed in each ownship's body frame from the pairwise states
[rho, theta, psi, v_own, v_int] (`dac.sim.traffic.observe`), so the CAS works wherever the
others do; it is one vectorised pass over all pairs and a segmented sum per ownship (the
reference, `command`). On the numba backend the airspace's whole step runs in one compiled
kernel instead (`airspace_step`, `dac.cas.kernels_mvp`: same advisories, turn rates within
1e-9 rad/s, tests/test_kernels_mvp.py).

Variants: `continuous` flies the MVP turn rate itself (`command` returns it per aircraft),
`quantised` flies the nearest of the five advisories' rates, so that the comparison with the
table CAS is about the decision logic alone. Both report an advisory index per aircraft
(the nearest advisory, or COC), which is what the alert counts and traces record.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dac.core.config import require
from dac.core.geometry import wrap_pi
from dac.table.mdp import COC

VARIANTS = ("continuous", "quantised")
RESUMES = ("past_cpa", "route_clear", "no_conflict")
# `cas.step_version`: the version of the compiled airspace step (dac.cas.kernels_mvp) this
# code flies
STEP_VERSION = 1


@dataclass
class Cpa:
    """Closest point of approach of pairs (m,), in the ownship's body frame."""

    d: np.ndarray        # (m, 2) relative position of the intruder, m
    u: np.ndarray        # (m, 2) relative velocity of the intruder, m/s
    t_cpa: np.ndarray    # (m,) s (0 when the relative velocity is ~0)
    d_cpa: np.ndarray    # (m,) m
    t_in: np.ndarray     # (m,) s, entry into the protected zone (-inf if never leaves)
    t_out: np.ndarray    # (m,) s, exit (+inf if never leaves; nan when never inside)


def relative_vectors(states: np.ndarray, own_heading_offset=None):
    """(d, u): intruder position and velocity relative to the ownship, body frame (x ahead).

    `own_heading_offset` (m,) rad rotates the ownship's velocity by that angle (the velocity
    it would fly after turning by it); the intruder's is unchanged.
    """
    rho, theta, psi, vo, vi = states.T
    d = np.stack([rho * np.cos(theta), rho * np.sin(theta)], axis=1)
    off = np.zeros_like(rho) if own_heading_offset is None else own_heading_offset
    u = np.stack([vi * np.cos(psi) - vo * np.cos(off), vi * np.sin(psi) - vo * np.sin(off)],
                 axis=1)
    return d, u


def closest_approach(d: np.ndarray, u: np.ndarray, radius: float) -> Cpa:
    """Time, distance and zone entry/exit times of the closest approach of pairs (m, 2)."""
    uu = np.einsum("ij,ij->i", u, u)
    moving = uu > 1e-12
    t_cpa = np.where(moving, -np.einsum("ij,ij->i", d, u) / np.where(moving, uu, 1.0), 0.0)
    cpa = d + u * t_cpa[:, None]
    d_cpa = np.hypot(cpa[:, 0], cpa[:, 1])
    inside_cpa = d_cpa < radius
    half = np.sqrt(np.maximum(radius**2 - d_cpa**2, 0.0)) / np.sqrt(np.where(moving, uu, 1.0))
    # a pair with no relative motion stays where it is: inside for ever or never
    half = np.where(moving, half, np.inf)
    t_in = np.where(inside_cpa, t_cpa - half, np.nan)
    t_out = np.where(inside_cpa, t_cpa + half, np.nan)
    return Cpa(d, u, t_cpa, d_cpa, t_in, t_out)


def in_conflict(cpa: Cpa, lookahead_s: float) -> np.ndarray:
    """(m,) bool: the projected intrusion starts within the look-ahead and has not ended."""
    with np.errstate(invalid="ignore"):
        return (cpa.t_in <= lookahead_s) & (cpa.t_out > 0.0)


def mvp_displacement(cpa: Cpa, radius: float, factor: float, headon_dcpa: float,
                     tcpa_floor: float) -> np.ndarray:
    """(m, 2) MVP change of the ownship's velocity for each pair (BlueSky's `MVP`, horizontal).

    The intruder's position at CPA, `d + u t_cpa`, is pushed out to the zone edge R*factor;
    the ownship moves the other way by (R f - d_cpa) / |t_cpa| (|t_cpa| floored at
    `tcpa_floor`). A nearly head-on pair (d_cpa <= headon_dcpa) uses the line of sight
    rotated clockwise instead, so both aircraft of a symmetric head-on turn left.
    """
    d, u = cpa.d, cpa.u
    r = radius * factor
    dcpa_vec = d + u * cpa.t_cpa[:, None]
    dabs = cpa.d_cpa.copy()
    rho = np.hypot(d[:, 0], d[:, 1])
    intrusion = r - dabs
    headon = dabs <= headon_dcpa
    if headon.any():
        dabs[headon] = headon_dcpa
        los = d[headon] / np.maximum(rho[headon], 1e-9)[:, None]
        dcpa_vec[headon] = np.stack([los[:, 1], -los[:, 0]], axis=1) * headon_dcpa
    t = np.maximum(np.abs(cpa.t_cpa), tcpa_floor)
    # intruder outside the (enlarged) zone: aim a little wider so the new path does not graze
    outside = (r < rho) & (dabs < rho)
    with np.errstate(invalid="ignore", divide="ignore"):
        erratum = np.cos(np.arcsin(np.clip(r / rho, -1, 1)) - np.arcsin(np.clip(dabs / rho, -1, 1)))
        push = np.where(outside, r / np.where(outside, erratum, 1.0) - dabs, intrusion)
    return -(push / (t * dabs))[:, None] * dcpa_vec


class MvpStep(NamedTuple):
    """A whole airspace step of the `mvp` CAS from one kernel (`MVP.airspace_step`)."""

    counts: np.ndarray     # (n,) intruders each aircraft senses
    close: np.ndarray      # (k, 2) pairs i < j closer than the NMAC radius
    advisory: np.ndarray   # (n,) advisory index (COC: none)
    nearest: np.ndarray    # (n,) nearest sensed intruder, -1 for none
    turn_rate: np.ndarray  # (n,) rad/s flown, NaN where COC
    conflicts: np.ndarray  # (c, 2) directed pairs (own, intruder) in conflict
    los: np.ndarray        # (l, 2) pairs i < j closer than the protected-zone radius


@dataclass
class MVP:
    """The `mvp` CAS: state-based detection + MVP resolution (see the module docstring)."""

    name: str
    variant: str
    radius: float          # protected zone, m
    lookahead_s: float
    factor: float          # resolution factor on the zone radius
    headon_dcpa: float     # m
    tcpa_floor: float      # s
    resume: str
    dt: float              # s, simulator step
    turn_rates: np.ndarray  # (5,) rad/s of the advisories SR..SL
    bounce: float          # rad, past_cpa: a pair with headings this close "bounces"
    continuity: float      # past_cpa: a remembered pair moved at most this many steps' flight
    # numba: `airspace_step` runs the airspace's whole step in `dac.cas.kernels_mvp`; numpy: the
    # simulator senses and observes and calls `command` (the reference, always used elsewhere)
    backend: str = "numpy"

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        """Forget the resolution pairs (the `past_cpa` memory)."""
        self._keys = np.empty(0, dtype=np.int64)     # directed (own id, intruder id) keys
        self._xy = np.empty((0, 4))                   # both positions when last seen
        self._conflicts_seen = 0                      # the last compiled step's conflicts

    @property
    def max_turn(self) -> float:
        return float(np.max(np.abs(self.turn_rates)))

    def detect(self, obs, heading_offset=None) -> tuple[Cpa, np.ndarray]:
        """CPA of every pair of `obs` and its conflict flag (m,)."""
        off = None if heading_offset is None else heading_offset[obs.own]
        cpa = closest_approach(*relative_vectors(obs.states, off), self.radius)
        return cpa, in_conflict(cpa, self.lookahead_s)

    def command(self, obs) -> tuple[np.ndarray, np.ndarray]:
        """(advisory (n,) int, turn rate (n,) rad/s, NaN where COC) of every aircraft."""
        n = obs.n
        cpa, conf = self.detect(obs)
        dv = mvp_displacement(cpa, self.radius, self.factor, self.headon_dcpa,
                              self.tcpa_floor)
        own = obs.own[conf]
        dvx = np.bincount(own, dv[conf, 0], minlength=n)
        dvy = np.bincount(own, dv[conf, 1], minlength=n)
        active = np.bincount(own, minlength=n) > 0
        hold = np.zeros(n, dtype=bool)
        if self.resume == "past_cpa":
            hold = self._resolving(obs, cpa, conf)
        elif self.resume == "route_clear" and obs.own.size:
            # resume only when the heading straight at the destination is conflict free
            _, conf_dest = self.detect(obs, heading_offset=obs.dest_heading_error)
            hold = np.bincount(obs.own[conf_dest], minlength=n) > 0
        return self._advisories(obs.speed, dvx, dvy, active, hold)

    def _advisories(self, speed, dvx, dvy, active, hold) -> tuple[np.ndarray, np.ndarray]:
        """(advisory, turn rate) from the summed MVP displacements (n,) m/s, `active` (in a
        conflict) and `hold` (the resume rule keeps the heading; ignored where active)."""
        # heading only, speed kept: the body-frame angle of the new velocity
        turn = np.arctan2(dvy, speed + dvx)
        rate = np.clip(turn / self.dt, -self.max_turn, self.max_turn)
        hold = ~active & hold
        rate = np.where(hold, 0.0, rate)
        nearest = np.argmin(np.abs(rate[:, None] - self.turn_rates[None, :]), axis=1)
        if self.variant == "quantised":
            rate = self.turn_rates[nearest]
        alert = active | hold
        advisory = np.where(alert, nearest, COC).astype(np.int64)
        return advisory, np.where(alert, rate, np.nan)

    def airspace_step(self, xy, heading, speed, sensing_range: float, nmac_radius: float,
                      ids=None, dest=None, resume: str | None = None) -> MvpStep | None:
        """`MvpStep` of a whole airspace step from positions (m), headings (rad), speeds
        (m/s), persistent ids and destinations (n, 2), in one compiled kernel
        (`dac.cas.kernels_mvp`, no pair arrays); updates the past_cpa memory as `command` does.
        `resume` overrides the CAS's rule (`no_conflict` for detection alone: no memory).
        None on the numpy backend (then the simulator senses, observes and calls `command`)."""
        if self.backend != "numba":
            return None
        import numba

        from dac.cas.kernels_mvp import advisories, mvp_step

        rule = self.resume if resume is None else resume
        n = xy.shape[0]
        xy = np.ascontiguousarray(xy, dtype=np.float64)
        heading = np.ascontiguousarray(heading, dtype=np.float64)
        speed = np.ascontiguousarray(speed, dtype=np.float64)
        ids = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, dtype=np.int64)
        if rule == "route_clear":
            d = np.asarray(dest, dtype=np.float64) - xy
            off = wrap_pi(np.arctan2(d[:, 1], d[:, 0]) - heading)  # Observations'
        else:
            off = np.zeros(n)
        keys, kxy = self._keys, self._xy                # the kernel bisects the keys
        if keys.size > 1 and not (keys[1:] > keys[:-1]).all():   # ids not by index
            order = np.argsort(keys, kind="stable")
            keys, kxy = keys[order], kxy[order]
        step = float(np.max(speed)) * self.dt * self.continuity if n else 0.0
        (counts, close, nearest, dv, active, hold, keys, kxy, conflicts,
         los) = mvp_step(xy, heading, speed, ids, off, float(sensing_range),
                         float(nmac_radius), self.radius, self.lookahead_s, self.factor,
                         self.headon_dcpa, self.tcpa_floor, RESUMES.index(rule), self.bounce,
                         step, keys, np.ascontiguousarray(kxy),
                         numba.get_num_threads(), self._conflicts_seen)
        self._conflicts_seen = len(conflicts)
        if rule == "past_cpa":
            self._keys, self._xy = keys, kxy
        # `_advisories` compiled after numpy's arctan2 (libm's atan2 differs in the last bits)
        advisory, rate = advisories(np.arctan2(dv[:, 1], speed + dv[:, 0]), active, hold,
                                    self.dt, self.max_turn, self.turn_rates,
                                    self.variant == "quantised", COC)
        return MvpStep(counts, close, advisory, nearest, rate, conflicts, los)

    def advise(self, obs) -> np.ndarray:
        return self.command(obs)[0]

    def _resolving(self, obs, cpa: Cpa, conf: np.ndarray) -> np.ndarray:
        """(n,) bool: aircraft with a remembered resolution pair not yet done (BlueSky's
        resume-after-CPA rule); updates the memory."""
        n = obs.n
        ids = np.asarray(obs.ids, dtype=np.int64)
        keys = (ids[obs.own] << 31) | ids[obs.intruder]
        xy = np.concatenate([obs.xy[obs.own], obs.xy[obs.intruder]], axis=1)
        # remembered pairs still sensed, flown by the same aircraft (moved <= one step)
        order = np.argsort(keys, kind="stable")
        found = np.zeros(self._keys.size, dtype=bool)
        pos = np.zeros(self._keys.size, dtype=np.int64)
        if keys.size and self._keys.size:
            pos = np.minimum(np.searchsorted(keys[order], self._keys), keys.size - 1)
            found = keys[order][pos] == self._keys
        rows = order[pos[found]]
        step = float(np.max(obs.speed)) * self.dt * self.continuity if n else 0.0
        moved = np.abs(xy[rows] - self._xy[found])
        same = np.hypot(moved[:, 0], moved[:, 1]) <= step
        same &= np.hypot(moved[:, 2], moved[:, 3]) <= step
        mem = np.zeros(keys.size, dtype=bool)
        mem[rows[same]] = True
        mem |= conf
        # BlueSky keeps a pair while not past CPA, in a loss of separation, or bouncing
        converging = np.einsum("ij,ij->i", cpa.d, cpa.u) < 0.0
        rho = obs.states[:, 0]
        psi = np.abs(np.mod(obs.states[:, 2] + np.pi, 2 * np.pi) - np.pi)
        bouncing = (psi < self.bounce) & (rho < self.radius * self.factor)
        keep = mem & (converging | (rho < self.radius) | bouncing)
        self._keys, self._xy = keys[keep], xy[keep]
        return np.bincount(obs.own[keep], minlength=n) > 0


def mvp_cas(cfg) -> MVP:
    """The `mvp` CAS from `cfg.cas` (conf/cas/mvp.yaml) and the advisories of `cfg.mdp`."""
    from dac.table.vi import check_backend

    c = cfg.cas
    require(c.variant in VARIANTS, "cas.variant", f"must be one of {', '.join(VARIANTS)}",
            c.variant)
    require(c.resume in RESUMES, "cas.resume", f"must be one of {', '.join(RESUMES)}", c.resume)
    require(c.get("step_version") == STEP_VERSION, "cas.step_version",
            f"must be {STEP_VERSION} (the compiled MVP step of this code)", c.get("step_version"))
    return MVP(str(c.name), str(c.variant), float(c.nmac_radius_m) * float(c.pz_margin),
               float(c.lookahead_s), float(c.resolution_factor), float(c.headon_dcpa_m),
               float(c.tcpa_floor_s), str(c.resume), float(cfg.sim.dt),
               np.deg2rad(np.asarray(cfg.mdp.turn_rates_deg_s, dtype=float)),
               float(np.deg2rad(c.bounce_deg)), float(c.continuity),
               check_backend(str(cfg.get("backend", "numba"))))
