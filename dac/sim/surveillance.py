"""Imperfect surveillance and unequipped traffic in the airspace (`sim.surveillance`,
`sim.equipage`): what each aircraft sees of the others, and who flies a CAS at all.

Each ownship receives one report per intruder and step. A report gives the intruder's
position, heading and speed as they were `latency_steps` steps ago, plus independent
Gaussian errors (`pos_sigma_m` per axis, `heading_sigma_deg`, `speed_sigma_ms`), drawn per
(ownship, intruder, step): every aircraft has its own picture. A report is missing with
probability `dropout_p`; the ownship then keeps the last report it had of that intruder for
up to `hold_steps` steps (it ages: its position is as old as it is), after which the intruder
is not sensed until a report arrives. An intruder is sensed when its reported position lies
within `sim.sensing_range`. The truth still decides every metric (NMAC, encounters, routes).

`sim.equipage.fraction` of the flights (drawn per flight from the seed) fly their routes
without a CAS: their advisory is always COC. They are sensed like everyone else and count in
every metric; the airspace row then also splits the NMAC pair-steps by the equipage of the
two aircraft.

The draws use their own generator streams, so the traffic of a seed is the same with any
surveillance. With every number at zero (`ideal`, the default) none of this runs: the
airspace step is the one without surveillance, bit for bit.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from dac.core.config import require
from dac.core.geometry import relative_state, wrap_2pi
from dac.sim.traffic import Observations, sense_pairs

# generator streams of the draws (TRAFFIC_STREAM is 1): reports, and who is equipped
REPORT_STREAM = 2
EQUIPAGE_STREAM = 3


@dataclass(frozen=True)
class SurveillanceModel:
    """The report error model (units in the names); all zero is ideal surveillance."""

    pos_sigma_m: float = 0.0
    heading_sigma_deg: float = 0.0
    speed_sigma_ms: float = 0.0
    latency_steps: int = 0
    dropout_p: float = 0.0
    hold_steps: int = 0

    @property
    def ideal(self) -> bool:
        return (self.pos_sigma_m == 0 and self.heading_sigma_deg == 0 and
                self.speed_sigma_ms == 0 and self.latency_steps == 0 and self.dropout_p == 0)

    @classmethod
    def from_config(cls, sim) -> SurveillanceModel:
        s = sim.get("surveillance") or {}
        model = cls(**{k: s.get(k, getattr(cls, k)) for k in cls.__dataclass_fields__})
        for key in ("pos_sigma_m", "heading_sigma_deg", "speed_sigma_ms"):
            v = getattr(model, key)
            require(isinstance(v, (int, float)) and v >= 0, f"sim.surveillance.{key}",
                    "must be a number >= 0", v)
        for key in ("latency_steps", "hold_steps"):
            v = getattr(model, key)
            require(isinstance(v, int) and not isinstance(v, bool) and v >= 0,
                    f"sim.surveillance.{key}", "must be an integer >= 0", v)
        require(0 <= model.dropout_p < 1, "sim.surveillance.dropout_p", "must be in [0, 1)",
                model.dropout_p)
        return model


def equipage_fraction(sim) -> float:
    frac = (sim.get("equipage") or {}).get("fraction", 0.0)
    require(isinstance(frac, (int, float)) and 0 <= frac <= 1, "sim.equipage.fraction",
            "must be a number in [0, 1]", frac)
    return float(frac)


def draw_equipped(n_flights: int, fraction_unequipped: float, seed: int) -> np.ndarray:
    """(n_flights,) bool: which flights carry the CAS, drawn per flight from the seed."""
    rng = np.random.default_rng([EQUIPAGE_STREAM, int(seed)])
    return rng.random(n_flights) >= fraction_unequipped


def pair_key(own_ids: np.ndarray, intruder_ids: np.ndarray) -> np.ndarray:
    return (np.asarray(own_ids, np.int64) << 31) | np.asarray(intruder_ids, np.int64)


class Surveillance:
    """The reports of one airspace run, step by step (`observe` once per step)."""

    def __init__(self, model: SurveillanceModel, sensing_range: float, max_speed: float,
                 dt: float, seed):
        self.model = model
        self.sensing_range = float(sensing_range)
        # `seed`: the run's seed, or a tuple of ints (a stress batch: seed, N, batch)
        seeds = [int(s) for s in (seed if isinstance(seed, (tuple, list)) else (seed,))]
        self.rng = np.random.default_rng([REPORT_STREAM, *seeds])
        # the true states of the last latency + 1 steps: (ids, xy, heading, speed)
        self.history: deque = deque(maxlen=model.latency_steps + 1)
        # candidate pairs are searched this much beyond the sensing range: the reported
        # position may lie up to ~5 sigma and (latency + hold) steps of flight away
        self.margin = 5.0 * model.pos_sigma_m + (model.latency_steps + model.hold_steps + 1) \
            * float(max_speed) * float(dt)
        # the reports each ownship holds: keys (sorted), states (k, 4) x, y, heading, speed,
        # and their age in steps
        self.held_keys = np.empty(0, np.int64)
        self.held_states = np.empty((0, 4))
        self.held_age = np.empty(0, np.int64)

    def reported(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(available (n,) bool, states (n, 4)) of each current aircraft as of latency steps
        ago (an aircraft airborne for less than that, or any aircraft in the run's first
        latency steps, has no report yet)."""
        if len(self.history) < self.history.maxlen:
            return np.zeros(ids.size, bool), np.zeros((ids.size, 4))
        old_ids, xy, heading, speed = self.history[0]
        pos = np.minimum(np.searchsorted(old_ids, ids), max(old_ids.size - 1, 0))
        have = (old_ids.size > 0) & (old_ids[pos] == ids) if old_ids.size else \
            np.zeros(ids.size, bool)
        states = np.zeros((ids.size, 4))
        states[have] = np.column_stack([xy[pos[have]], heading[pos[have]], speed[pos[have]]])
        return have, states

    def observe(self, xy, heading, speed, dest, prev_dist, ids, route_len=None,
                candidates=None) -> Observations:
        """This step's observations: every ownship's reported states of the intruders it
        senses, sorted by ownship (the Observations the CAS read). `candidates` (k, 2): the
        pairs that may sense each other (a stress batch's episodes); None: any two aircraft.
        `ids` must be ascending (persistent ids in take-off order)."""
        m = self.model
        self.history.append((np.asarray(ids, np.int64), xy.copy(), heading.copy(),
                             speed.copy()))
        reach = self.sensing_range + self.margin
        if candidates is None:
            pairs = sense_pairs(xy, reach)
        else:
            pairs = np.asarray(candidates, np.int64).reshape(-1, 2)
            d = xy[pairs[:, 1]] - xy[pairs[:, 0]]
            pairs = pairs[np.hypot(d[:, 0], d[:, 1]) <= reach]
        own = np.concatenate([pairs[:, 0], pairs[:, 1]])
        intr = np.concatenate([pairs[:, 1], pairs[:, 0]])
        have, src = self.reported(ids)
        own, intr = own[have[intr]], intr[have[intr]]
        k = own.size
        rep = src[intr].copy()
        noise = self.rng.standard_normal((k, 4))
        rep[:, :2] += m.pos_sigma_m * noise[:, :2]
        rep[:, 2] = wrap_2pi(rep[:, 2] + np.deg2rad(m.heading_sigma_deg) * noise[:, 2])
        rep[:, 3] = np.maximum(rep[:, 3] + m.speed_sigma_ms * noise[:, 3], 0.0)
        received = self.rng.random(k) >= m.dropout_p
        keys = pair_key(ids[own], ids[intr])
        age = np.zeros(k, np.int64)
        # a missing report: the last one held, while it is young enough
        if self.held_keys.size and (~received).any():
            lost = np.flatnonzero(~received)
            pos = np.minimum(np.searchsorted(self.held_keys, keys[lost]),
                             self.held_keys.size - 1)
            hit = self.held_keys[pos] == keys[lost]
            hit &= self.held_age[pos] + 1 <= m.hold_steps
            rows, pos = lost[hit], pos[hit]
            rep[rows] = self.held_states[pos]
            age[rows] = self.held_age[pos] + 1
            received[rows] = True
        own, intr, keys, rep, age = own[received], intr[received], keys[received], \
            rep[received], age[received]
        order = np.argsort(keys, kind="stable")
        self.held_keys, self.held_states, self.held_age = keys[order], rep[order], age[order]
        states = relative_state(xy[own], heading[own], speed[own], rep[:, :2], rep[:, 2],
                                rep[:, 3])
        sensed = states[:, 0] <= self.sensing_range
        own, intr, states = own[sensed], intr[sensed], states[sensed]
        order = np.argsort(own, kind="stable")
        return Observations(own[order], intr[order], states[order], xy, heading, speed, dest,
                            prev_dist, ids, route_len)
