"""Aircraft kinematics, steering and sensing shared by every simulator (SPEC section 4).

Aircraft are a structure of arrays: positions (n, 2), headings (n,), speeds (n,),
destinations (n, 2). Headings are radians counter-clockwise from east; a positive turn rate
turns left (the conventions of `dac.core.geometry` and of the pairwise MDP).

One step of any simulator is: sense (pairs within the sensing range), every aircraft's CAS
decides from those observations, then every aircraft turns and moves at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dac.core.config import check_tree
from dac.core.geometry import relative_state, wrap_2pi, wrap_pi
from dac.table.mdp import COC


@dataclass(frozen=True)
class Kinematics:
    """Step length, advisory turn rates and the COC steering law, from the config."""

    dt: float
    turn_rates: np.ndarray   # (5,) rad/s of the advisories SR..SL
    max_turn: float          # rad/s, COC's turn rate towards the destination
    snap: float              # rad, below this heading error COC points straight at it
    # the authors' snap test (CASIM go_to_dest): |bearing - heading| with both in [-pi, pi],
    # not wrapped, so near +/-pi an aircraft turns a step past its destination bearing
    unwrapped_error: bool = False

    @classmethod
    def from_config(cls, cfg, unwrapped_error: bool = False) -> Kinematics:
        sim = cfg.sim
        check_tree(sim, "sim")
        rates = np.deg2rad(np.asarray(cfg.mdp.turn_rates_deg_s, dtype=float))
        return cls(float(sim.dt), rates, float(np.deg2rad(sim.steering.max_turn_deg_s)),
                   float(np.deg2rad(sim.steering.snap_deg)), bool(unwrapped_error))

    def new_headings(self, xy, heading, dest, advisory, turn_rate=None) -> np.ndarray:
        """Headings after one step's turn.

        Under COC an aircraft turns towards its destination at `max_turn` until its heading
        error falls below `snap`, and then points straight at it; under an advisory it turns
        at the advisory's rate, or at `turn_rate` (n,) rad/s where that is given and not NaN
        (a CAS with a continuous turn command, see `decide`). With `unwrapped_error` the snap
        test takes the authors' unwrapped error (the turn direction is the shorter side
        either way).
        """
        advisory = np.asarray(advisory)
        to_dest = np.arctan2(dest[:, 1] - xy[:, 1], dest[:, 0] - xy[:, 0])
        err = wrap_pi(to_dest - heading)
        coc = advisory == COC
        step = self.max_turn * self.dt
        snap_err = np.abs(to_dest - wrap_pi(heading)) if self.unwrapped_error else np.abs(err)
        steered = np.where(snap_err < self.snap, to_dest, heading + np.sign(err) * step)
        rate = self.turn_rates[np.where(coc, 0, advisory)]
        if turn_rate is not None:
            rate = np.where(np.isnan(turn_rate), rate, turn_rate)
        turned = heading + rate * self.dt
        return wrap_2pi(np.where(coc, steered, turned))

    def move(self, xy, heading, speed) -> np.ndarray:
        """Positions after flying `speed * dt` along `heading`."""
        d = (speed * self.dt)[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
        return xy + d


def decide(cas, obs) -> tuple[np.ndarray, np.ndarray | None]:
    """(advisory (n,), turn rate (n,) rad/s or None) of a CAS for one step's observations.

    A CAS with a continuous turn command (e.g. `dac.cas.mvp.MVP`) has `command(obs)`, returning
    its advisory indices and the turn rate it flies (NaN: the advisory's own rate); the
    others have `advise(obs)` alone.
    """
    command = getattr(cas, "command", None)
    if command is None:
        return cas.advise(obs), None
    return command(obs)


def sense_pairs(xy: np.ndarray, sensing_range: float) -> np.ndarray:
    """Unordered pairs (k, 2), i < j, of aircraft within `sensing_range`, via a k-d tree."""
    from scipy.spatial import cKDTree  # here: a compiled airspace step never needs it

    if xy.shape[0] < 2:
        return np.empty((0, 2), dtype=np.int64)
    tree = cKDTree(xy)
    return tree.query_pairs(r=sensing_range, output_type="ndarray").astype(np.int64)


@dataclass
class Observations:
    """What every aircraft senses at one step: its pairwise states, grouped by ownship.

    Pairs are ordered (one row per ownship-intruder pair, both directions of each sensed
    pair) and sorted by ownship, so that the rows of ownship i are
    `starts[i]:starts[i] + counts[i]`. Per-aircraft fields describe all n aircraft, for the
    CAS that need more than the pairwise states (destination features, persistent ids).
    """

    own: np.ndarray          # (m,) ownship index of each pair, ascending
    intruder: np.ndarray     # (m,) intruder index
    states: np.ndarray       # (m, 5) [rho, theta, psi, v_own, v_int]
    xy: np.ndarray           # (n, 2)
    heading: np.ndarray      # (n,)
    speed: np.ndarray        # (n,)
    dest: np.ndarray         # (n, 2)
    prev_dist: np.ndarray    # (n,) distance to destination at the previous step
    ids: np.ndarray          # (n,) persistent aircraft ids
    # (n,) m, each flight's nominal route length (origin to destination), where the
    # simulator has one (the airspace); None elsewhere
    route_len: np.ndarray | None = None
    counts: np.ndarray = field(init=False)   # (n,) intruders sensed by each aircraft
    starts: np.ndarray = field(init=False)   # (n,) first pair row of each aircraft

    def __post_init__(self):
        n = self.xy.shape[0]
        self.counts = np.bincount(self.own, minlength=n)
        self.starts = np.concatenate([[0], np.cumsum(self.counts)[:-1]]).astype(np.int64)

    @property
    def n(self) -> int:
        return self.xy.shape[0]

    @property
    def dest_dist(self) -> np.ndarray:
        """(n,) distance of each aircraft to its destination."""
        return np.hypot(*(self.dest - self.xy).T)

    @property
    def dest_heading_error(self) -> np.ndarray:
        """(n,) bearing of the destination minus heading, in [-pi, pi)."""
        d = self.dest - self.xy
        return wrap_pi(np.arctan2(d[:, 1], d[:, 0]) - self.heading)


def observe(xy, heading, speed, dest, pairs, sensing_range=None, prev_dist=None,
            ids=None, both_directions=True, backend="numpy", route_len=None) -> Observations:
    """Observations from candidate pairs (k, 2).

    Each pair (i, j) gives the rows "i senses j" and, with `both_directions`, "j senses i"
    (without it the pairs are directed: only the first aircraft senses the second). Pairs
    farther than `sensing_range` are dropped when it is given (candidate pairs from an
    enumeration rather than from `sense_pairs`).

    `backend` "numba" sorts and forms the states in the compiled `dac.table.kernels.pair_states`
    (np.arctan2 still gives the bearings); "numpy" is the reference below. Both give the
    same arrays bit for bit (tests/test_kernels.py).
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if sensing_range is not None and pairs.size:
        d = xy[pairs[:, 1]] - xy[pairs[:, 0]]
        pairs = pairs[np.hypot(d[:, 0], d[:, 1]) <= sensing_range]
    if backend not in ("numpy", "numba"):
        raise ValueError(f"backend={backend!r}: must be numba or numpy")
    if backend == "numba":
        own, intr, states = _pair_states_compiled(xy, heading, speed, pairs, both_directions)
    else:
        own, intr, states = _pair_states_numpy(xy, heading, speed, pairs, both_directions)
    n = xy.shape[0]
    if prev_dist is None:
        prev_dist = np.hypot(*(dest - xy).T)
    if ids is None:
        ids = np.arange(n)
    return Observations(own, intr, states, xy, heading, speed, dest, prev_dist, ids, route_len)


def _pair_states_numpy(xy, heading, speed, pairs, both_directions):
    """(own, intruder, states) of the directed pairs, sorted by ownship: the reference."""
    if both_directions:
        own = np.concatenate([pairs[:, 0], pairs[:, 1]])
        intr = np.concatenate([pairs[:, 1], pairs[:, 0]])
    else:
        own, intr = pairs[:, 0], pairs[:, 1]
    order = np.argsort(own, kind="stable")
    own, intr = own[order], intr[order]
    states = relative_state(xy[own], heading[own], speed[own], xy[intr], heading[intr],
                            speed[intr]).reshape(-1, 5)
    return own, intr, states


def _pair_states_compiled(xy, heading, speed, pairs, both_directions):
    """What `_pair_states_numpy` gives, from the compiled counting sort (`dac.table.kernels`)."""
    from dac.table.kernels import pair_states, pair_theta

    xy = np.ascontiguousarray(xy, dtype=np.float64)
    heading = np.ascontiguousarray(heading, dtype=np.float64)
    speed = np.ascontiguousarray(speed, dtype=np.float64)
    own, intr, states, dx, dy = pair_states(xy, heading, speed, np.ascontiguousarray(pairs),
                                            bool(both_directions))
    # numpy's arctan2, as `geometry.relative_state` takes it (its SIMD loop is not libm's)
    pair_theta(states, np.arctan2(dy, dx), heading, own)
    return own, intr, states
