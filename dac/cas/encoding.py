"""Network input of the deep correction (paper section "State Space"; SPEC section 3).

The correction network sees 23 numbers per ownship: 4 slots of a pairwise state
[rho, theta, psi, v_own, v_int], each scaled, then 3 destination features
[heading error / pi, distance to destination / 10 km, previous distance / 10 km].
An empty slot is all zeros.

Two ways to fill the slots from the intruders within sensing range:

- ``sector``: slot k holds the closest intruder whose relative bearing theta lies in
  [k * 90 deg, (k + 1) * 90 deg) (theta measured counter-clockwise from the ownship heading,
  so slot 0 is front-left, 1 rear-left, 2 rear-right, 3 front-right);
- ``closest``: the 4 closest intruders, nearest first;
- ``attention`` (beyond the paper, issue 37): the `max_intruders` (K, default 16) closest
  intruders, nearest first, for a permutation-invariant network
  (`dac.correction.network.AttentionCorrectionNet`). Its input is K * 5 + K + 3 numbers:
  the K scaled slots, then K presence flags (1.0 / 0.0), then the 3 destination features.

`Encoder.n_slots` (4, or K) and `Encoder.obs_dim` (23, or 6 K + 3) give the sizes; the
module constants N_SLOTS and OBS_DIM are the paper's 4-slot ones.

Everything is vectorised over many ownships: the simulator hands over every sensed pair of a
step at once, as pairwise states plus the index of the ownship each pair belongs to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dac.core.config import check_tree, require
from dac.core.geometry import TWO_PI, wrap_pi

ENCODINGS = ("sector", "closest", "attention")
# the encodings with the paper's 4 slots and 23 inputs (the compiled kernels' only ones)
SLOT_ENCODINGS = ("sector", "closest")
N_SLOTS = 4
SLOT_DIM = 5
DEST_DIM = 3
OBS_DIM = N_SLOTS * SLOT_DIM + DEST_DIM  # 23
# what the airspace's corrected CAS divides the destination distances by
# (sim.casim.dest_scale): the fixed scale.dest | each flight's nominal route length
DEST_SCALES = ("fixed", "route")


@dataclass(frozen=True)
class Encoder:
    """Slot selection and scaling; the numbers come from `cfg.correction.encoding_scale`."""

    scheme: str                 # "sector", "closest" or "attention"
    sensing_range: float        # m; intruders farther away are not encoded
    rho_scale: float = 1000.0   # m
    angle_scale: float = TWO_PI  # rad
    speed_scale: float = 50.0   # m/s
    dest_scale: float = 10000.0  # m
    max_intruders: int = 16     # slots of the attention encoding (correction.max_intruders)

    @classmethod
    def from_config(cls, corr_cfg) -> Encoder:
        check_tree(corr_cfg, "correction")
        scheme = str(corr_cfg.encoding)
        require(scheme in ENCODINGS, "correction.encoding",
                f"must be one of {', '.join(ENCODINGS)}", scheme)
        sc = corr_cfg.scale   # the scales' and range's bounds: dac.core.config.RULES
        k = int(corr_cfg.get("max_intruders", cls.max_intruders))
        require(k >= 1, "correction.max_intruders", "must be a positive integer", k)
        return cls(scheme=scheme, sensing_range=float(corr_cfg.sensing_range),
                   rho_scale=float(sc.rho), angle_scale=TWO_PI, speed_scale=float(sc.speed),
                   dest_scale=float(sc.dest), max_intruders=k)

    @property
    def n_slots(self) -> int:
        """Slots per ownship: 4 (sector, closest) or `max_intruders` (attention)."""
        return N_SLOTS if self.scheme in SLOT_ENCODINGS else int(self.max_intruders)

    @property
    def has_flags(self) -> bool:
        """Whether the input carries one presence flag per slot (attention)."""
        return self.scheme not in SLOT_ENCODINGS

    @property
    def obs_dim(self) -> int:
        """Length of the network input: 23 (4 x 5 + 3) or, for attention, 6 K + 3."""
        k = self.n_slots
        return k * SLOT_DIM + (k if self.has_flags else 0) + DEST_DIM

    # -- slots ---------------------------------------------------------------------------
    def select_slots(self, pair_states: np.ndarray, owner: np.ndarray, n_own: int
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Fill the K = `n_slots` slots of every ownship.

        pair_states (m, 5) [m, rad, rad, m/s, m/s] with theta, psi in [0, 2pi); owner (m,) the
        ownship index (0..n_own-1) of each pair, in any order. Returns the raw slot states
        (n_own, K, 5) (zeros where empty) and the presence mask (n_own, K).
        """
        return select_slots(pair_states, owner, n_own, self.scheme, self.sensing_range,
                            self.n_slots)

    def scale_slots(self, slots: np.ndarray, present: np.ndarray) -> np.ndarray:
        """(n, K, 5) raw slot states -> (n, 5 K) scaled network input, zeros where empty."""
        scale = np.array([self.rho_scale, self.angle_scale, self.angle_scale,
                          self.speed_scale, self.speed_scale])
        out = np.where(present[..., None], slots / scale, 0.0)
        return out.reshape(slots.shape[0], slots.shape[1] * SLOT_DIM)

    def encode(self, pair_states, owner, n_own, dest_features, dest_scale=None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Network input (n_own, obs_dim) float32, plus the raw slots (n_own, K, 5) and
        presence mask (n_own, K); for attention the input holds the K presence flags
        (1.0 / 0.0) between the scaled slots and the destination features.

        dest_features (n_own, 3) = [heading error rad, distance m, previous distance m], as
        returned by `destination_features`; the distances are divided by `dest_scale` (n_own,)
        m where given (e.g. each flight's nominal route length), else by `self.dest_scale`.
        """
        slots, present = self.select_slots(pair_states, owner, n_own)
        k = self.n_slots
        obs = np.empty((n_own, self.obs_dim), dtype=np.float32)
        obs[:, :k * SLOT_DIM] = self.scale_slots(slots, present)
        if self.has_flags:
            obs[:, k * SLOT_DIM:k * (SLOT_DIM + 1)] = present
        dest = np.asarray(dest_features, dtype=float).reshape(n_own, DEST_DIM)
        obs[:, -3] = dest[:, 0] / np.pi
        scale = self.dest_scale if dest_scale is None else np.asarray(dest_scale, dtype=float)
        obs[:, -2] = dest[:, 1] / scale
        obs[:, -1] = dest[:, 2] / scale
        return obs, slots, present


def select_slots(pair_states, owner, n_own: int, scheme: str, sensing_range: float,
                 n_slots: int = N_SLOTS) -> tuple[np.ndarray, np.ndarray]:
    """See `Encoder.select_slots`; `n_slots` is K (4 for sector; attention's max_intruders),
    the closest and attention encodings keep the K nearest, nearest first."""
    require(scheme in ENCODINGS, "correction.encoding", f"must be one of {', '.join(ENCODINGS)}",
            scheme)
    if scheme == "sector":
        require(n_slots == N_SLOTS, "n_slots", "the sector encoding has 4 slots", n_slots)
    s = np.asarray(pair_states, dtype=float).reshape(-1, SLOT_DIM)
    own = np.asarray(owner, dtype=np.int64).reshape(-1)
    slots = np.zeros((n_own, n_slots, SLOT_DIM))
    present = np.zeros((n_own, n_slots), dtype=bool)
    sensed = s[:, 0] <= sensing_range
    s, own = s[sensed], own[sensed]
    if s.shape[0] == 0:
        return slots, present
    rho = s[:, 0]
    if scheme == "sector":
        group = np.minimum((s[:, 1] // (np.pi / 2)).astype(np.int64), N_SLOTS - 1)
        # sort by (ownship, sector, rho); the first of each (ownship, sector) run is its slot
        order = np.lexsort((rho, group, own))
        key = own[order] * N_SLOTS + group[order]
        first = np.ones(order.size, dtype=bool)
        first[1:] = key[1:] != key[:-1]
        pick = order[first]
        slot = group[pick]
    else:  # closest, attention: the n_slots nearest
        order = np.lexsort((rho, own))
        o = own[order]
        start = np.ones(order.size, dtype=bool)
        start[1:] = o[1:] != o[:-1]
        run_start = np.maximum.accumulate(np.where(start, np.arange(order.size), 0))
        rank = np.arange(order.size) - run_start
        keep = rank < n_slots
        pick = order[keep]
        slot = rank[keep]
    slots[own[pick], slot] = s[pick]
    present[own[pick], slot] = True
    return slots, present


def destination_features(own_xy, own_heading, dest_xy, prev_distance) -> np.ndarray:
    """(n, 3) [heading error rad in [-pi, pi), distance m, previous distance m].

    The heading error is the ownship heading minus the bearing of its destination (positive:
    the destination lies to the right).
    """
    own_xy = np.asarray(own_xy, dtype=float).reshape(-1, 2)
    d = np.asarray(dest_xy, dtype=float).reshape(-1, 2) - own_xy
    bearing = np.arctan2(d[:, 1], d[:, 0])
    err = wrap_pi(np.asarray(own_heading, dtype=float) - bearing)
    dist = np.hypot(d[:, 0], d[:, 1])
    prev = np.broadcast_to(np.asarray(prev_distance, dtype=float), dist.shape)
    return np.stack([err, dist, prev], axis=1)


def fuse_max_min(q_rows: np.ndarray, present: np.ndarray, q_empty: np.ndarray) -> np.ndarray:
    """Low-fidelity value Q_lo (n, 6): min over the present slots of their Q rows.

    q_rows (n, K, 6) Q of each slot's pairwise state, present (n, K); an ownship with no
    present slot gets `q_empty` (6,) (the table's terminal values: COC is best).
    """
    masked = np.where(present[..., None], q_rows, np.inf)
    q_lo = masked.min(axis=1)
    none = ~present.any(axis=1)
    if none.any():
        q_lo[none] = q_empty
    return q_lo


def slot_q_lo(table, slots: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Q_lo (n, 6) of raw slots (n, K, 5) from a table with `q_values` (one batched lookup):
    for attention (K = max_intruders) VICASMulti's fusion when at most K are sensed."""
    n, k = slots.shape[:2]
    q_rows = np.zeros((n, k, 6))
    if present.any():
        q_rows[present] = table.q_values(slots[present])
    return fuse_max_min(q_rows, present, empty_q(table))


def empty_q(table) -> np.ndarray:
    """(6,) Q row used when no intruder is sensed: the table's terminal values."""
    q = getattr(table, "q_terminal", None)
    if q is None:
        q = table.q_values(np.array([[1e12, 0.0, 0.0, 50.0, 50.0]]))[0]
    return np.asarray(q, dtype=float)
