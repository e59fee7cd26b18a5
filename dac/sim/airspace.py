"""The airspace experiment (SPEC section 4): take-offs into a square, everyone flies one CAS.

Step t (dt seconds): the aircraft taking off at t appear at their origins; every aircraft
senses the others within the sensing range (k-d tree); the metrics of the step are counted
(aircraft-seconds, pairs inside the NMAC radius, encounter sizes); the CAS gives every
aircraft an advisory from these observations; all turn and move at once; those within the
arrival radius of their destination are removed.

The authors' simulator behaviours (CASIM, `parachutel/DeepCorrectionCAS`), off by default,
under `sim.casim`:
- `shared_sensor`: CASIM `create_ac(::Uniform_CAS, ::Uniform_Sensor, t)`
  (src/Airspace_Control_module.jl) gives every aircraft the same sensor object, and
  `update_all_dynamics` (src/update_dynamics.jl) moves every aircraft by COC when
  `isempty(ac.sensor.obs)`, i.e. when the LAST aircraft of the list (the newest airborne
  flight) senses nobody: every advisory of such a step is dropped. Our arrays keep CASIM's
  order (take-offs appended, arrivals removed in place), so that aircraft is the last row.
- `unwrapped_heading_error`: CASIM `go_to_dest` snaps onto the destination bearing by the
  unwrapped |bearing - heading| (see `Kinematics`).
- `dest_scale: route`: CASIM `normalize_obs!` (src/get_observation.jl) divides the corrected
  CAS's distance and previous distance to the destination by the flight's own nominal route
  length, so both start at 1.0 (`fixed`: by correction.scale.dest, as in training).

Common random numbers: the whole traffic (take-off counts, origins, destinations, initial
headings) is drawn up front from a generator seeded by `seed` alone, so every CAS flies the
same traffic for the same seed.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from dac.cas.encoding import DEST_SCALES
from dac.core.config import require
from dac.sim import metrics, record
from dac.sim.surveillance import Surveillance, SurveillanceModel, draw_equipped, equipage_fraction
from dac.sim.traffic import Kinematics, decide, observe, sense_pairs
from dac.table.mdp import COC
from dac.table.vi import check_backend

# generator streams: [stream, seed] keeps the traffic independent of anything else drawn
TRAFFIC_STREAM = 1


@dataclass
class Traffic:
    """Every flight of a run, drawn up front, in take-off order."""

    takeoff_step: np.ndarray   # (M,) step at which each flight appears (sorted)
    origin: np.ndarray         # (M, 2)
    dest: np.ndarray           # (M, 2)
    heading: np.ndarray        # (M,) initial heading

    @property
    def n(self) -> int:
        return self.takeoff_step.shape[0]


def takeoff_mean(rate: float, square_m: float, dt: float) -> float:
    """Mean number of take-offs per step: rate (flights / km^2 / h) x area x dt / 3600 s."""
    return rate * (square_m / 1000.0) ** 2 * dt / 3600.0


# mean distance between two points drawn uniformly in a unit square (closed form)
_MEAN_SQUARE_DISTANCE = (2 + math.sqrt(2) + 5 * math.log(1 + math.sqrt(2))) / 15


def expected_airborne(cfg) -> float:
    """Expected number of aircraft in the air in an airspace run (Little's law): the initial
    ones plus take-offs per second times the mean straight flight time (or the run's
    duration, if shorter). A CAS lengthens routes a little; this is the guard's scale."""
    sim = cfg.sim
    per_s = takeoff_mean(float(cfg.rate), float(sim.square_m), 1.0)
    flight_s = _MEAN_SQUARE_DISTANCE * float(sim.square_m) / float(sim.speed)
    return float(sim.n_initial) + per_s * min(flight_s, float(sim.duration_s))


def draw_traffic(sim, rate: float, seed: int, n_steps: int) -> Traffic:
    """The traffic of one run: n_initial flights at step 0, then Poisson take-offs per step."""
    rng = np.random.default_rng([TRAFFIC_STREAM, int(seed)])
    counts = rng.poisson(takeoff_mean(rate, sim.square_m, sim.dt), size=n_steps)
    counts[0] += int(sim.n_initial)
    m = int(counts.sum())
    takeoff = np.repeat(np.arange(n_steps), counts)
    origin = rng.uniform(0.0, sim.square_m, size=(m, 2))
    dest = rng.uniform(0.0, sim.square_m, size=(m, 2))
    heading = rng.uniform(0.0, 2.0 * np.pi, size=m)
    if sim.initial_heading == "destination":
        heading = np.mod(np.arctan2(*(dest - origin).T[::-1]), 2.0 * np.pi)
    return Traffic(takeoff, origin, dest, heading)


def validate(cfg) -> None:
    sim = cfg.sim
    require(sim.duration_s >= sim.dt, "sim.duration_s", f"must be >= sim.dt ({sim.dt})",
            sim.duration_s)
    require(sim.nmac_radius <= sim.sensing_range, "sim.nmac_radius",
            f"must be <= sim.sensing_range ({sim.sensing_range})", sim.nmac_radius)
    require(sim.initial_heading in ("uniform", "destination"), "sim.initial_heading",
            "must be 'uniform' or 'destination'", sim.initial_heading)
    for key in ("shared_sensor", "unwrapped_heading_error"):
        value = sim.casim[key]
        require(isinstance(value, bool), f"sim.casim.{key}", "must be true or false", value)
    record.validate(sim)
    SurveillanceModel.from_config(sim)
    equipage_fraction(sim)
    require(sim.casim.dest_scale in DEST_SCALES, "sim.casim.dest_scale",
            f"must be one of {', '.join(DEST_SCALES)}", sim.casim.dest_scale)
    numba_threads(sim.get("threads"))


class StageTimer:
    """Seconds spent in each stage of `Airspace.step` (benchmarks/speed/profile_multi.py): set
    `airspace.timer = StageTimer()`; `mark(stage)` charges the time since the previous mark
    (or `start()`) to `stage`, so a CAS may mark its own stages within "decide"."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._last = time.perf_counter()

    def start(self) -> None:
        self._last = time.perf_counter()

    def mark(self, stage: str) -> None:
        now = time.perf_counter()
        self.seconds[stage] = self.seconds.get(stage, 0.0) + now - self._last
        self._last = now


@dataclass
class StepInfo:
    """What one step saw (for tests and traces)."""

    t: int
    airborne: int
    nmac_pairs: int
    nmac_new: int
    alerts: int          # advisories flown (non-COC)
    dropped: int = 0     # non-COC advisories dropped by the shared sensor


def numba_threads(threads) -> int:
    """`sim.threads`: numba threads for the compiled airspace step, 1 to numba's thread pool
    (NUMBA_NUM_THREADS, every core unless set); None: the pool's current count."""
    import numba

    top = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        return numba.get_num_threads()
    require(isinstance(threads, int) and not isinstance(threads, bool) and 1 <= threads <= top,
            "sim.threads", f"must be null or an integer from 1 to {top} (NUMBA_NUM_THREADS)",
            threads)
    return threads


class Airspace:
    """The state of one airspace run (structure of arrays) and its running tallies."""

    def __init__(self, cfg, cas, traffic: Traffic | None = None, recorder=None):
        sim = cfg.sim
        self.sim = sim
        self.cas = cas
        # plain floats: OmegaConf attribute access is slow in the step loop
        self.speed = float(sim.speed)
        self.sensing_range = float(sim.sensing_range)
        self.nmac_radius = float(sim.nmac_radius)
        self.arrival_radius = float(sim.arrival_radius)
        self.shared_sensor = bool(sim.casim.shared_sensor)
        # stage timing of `step` (a StageTimer; None: off, the default)
        self.timer: StageTimer | None = None
        self.threads = numba_threads(sim.get("threads"))
        # how `observe` sorts the pairs and forms their states (same arrays either way)
        self.backend = check_backend(str(cfg.get("backend", "numba")))
        self.kin = Kinematics.from_config(
            cfg, unwrapped_error=bool(sim.casim.unwrapped_heading_error))
        self.n_steps = int(round(sim.duration_s / sim.dt))
        self.traffic = traffic or draw_traffic(sim, cfg.rate, cfg.seed, self.n_steps)
        # each flight's nominal route length, m (CASIM nominal_route_len)
        self.route_len = np.hypot(*(self.traffic.dest - self.traffic.origin).T)
        self.t = 0
        self._next = 0                            # next flight of the traffic to take off
        # the airborne aircraft
        self.ids = np.empty(0, dtype=np.int64)    # index into the traffic
        self.xy = np.empty((0, 2))
        self.heading = np.empty(0)
        self.flown = np.empty(0)
        self.prev_dist = np.empty(0)
        # tallies
        self.aircraft_steps = 0
        self.alert_steps = 0      # advisories flown (non-COC), aircraft-steps
        self.issued_steps = 0     # advisories the CAS gave (non-COC), before any drop
        self.enc_counts = np.zeros(len(metrics.ENCOUNTER_BINS), dtype=np.int64)
        self.nmac = metrics.NmacEventCounter()
        self.arrived_flown: list[np.ndarray] = []
        self.arrived_ids: list[np.ndarray] = []
        # locked pairs and the time series (dac.sim.record), fed once per step
        self.recorder = recorder if recorder is not None else record.Recorder(sim)
        # imperfect surveillance and unequipped flights (dac.sim.surveillance): None when
        # ideal / all equipped, the default, and then the step is the one without them
        model = SurveillanceModel.from_config(sim)
        self.surveillance = None if model.ideal else Surveillance(
            model, self.sensing_range, self.speed, float(sim.dt), int(cfg.seed))
        fraction = equipage_fraction(sim)
        self.equipped = draw_equipped(self.traffic.n, fraction, int(cfg.seed)) \
            if fraction > 0 else None
        self.nmac_by_equipage = np.zeros(3, dtype=np.int64)   # pair-steps: both, one, none

    @property
    def n(self) -> int:
        return self.ids.shape[0]

    @property
    def dest(self) -> np.ndarray:
        return self.traffic.dest[self.ids]

    def _take_off(self) -> None:
        steps = self.traffic.takeoff_step
        stop = int(np.searchsorted(steps, self.t, side="right"))
        if stop > self._next:
            new = np.arange(self._next, stop)
            self._next = stop
            origin = self.traffic.origin[new]
            self.ids = np.concatenate([self.ids, new])
            self.xy = np.concatenate([self.xy, origin])
            self.heading = np.concatenate([self.heading, self.traffic.heading[new]])
            self.flown = np.concatenate([self.flown, np.zeros(new.size)])
            self.prev_dist = np.concatenate(
                [self.prev_dist, np.hypot(*(self.traffic.dest[new] - origin).T)])

    def step(self) -> StepInfo:
        """One step: take-offs, pairs, observations, metrics, advisories, moves, arrivals
        (each timed by `self.timer`, a `StageTimer`, when set; None: no timing)."""
        kin = self.kin
        timer = self.timer
        if timer is not None:
            timer.start()
        self._take_off()
        n = self.n
        dest = self.dest
        speed = np.full(n, self.speed)
        if timer is not None:
            timer.mark("take-off")
        # a table CAS on the compiled backend does sense + observe + decide in one kernel
        # (with perfect surveillance and every flight equipped)
        plain = self.surveillance is None and self.equipped is None
        whole = getattr(self.cas, "airspace_step", None) \
            if self.backend == "numba" and plain else None
        fused = whole(self.xy, self.heading, speed, self.sensing_range, self.nmac_radius,
                      ids=self.ids, dest=dest) if whole is not None else None
        if fused is None:
            pairs = sense_pairs(self.xy, self.sensing_range)
            if timer is not None:
                timer.mark("pair search")
            if self.surveillance is None:
                obs = observe(self.xy, self.heading, speed, dest, pairs,
                              prev_dist=self.prev_dist, ids=self.ids, backend=self.backend,
                              route_len=self.route_len[self.ids])
                counts = obs.counts
            else:       # each ownship's reports; the true encounters for the metrics
                obs = self.surveillance.observe(self.xy, self.heading, speed, dest,
                                                self.prev_dist, self.ids,
                                                self.route_len[self.ids])
                counts = np.bincount(pairs.ravel(), minlength=n)
            if timer is not None:
                timer.mark("relative states")
            nearest = None
            d = self.xy[pairs[:, 1]] - self.xy[pairs[:, 0]]
            close = pairs[np.hypot(d[:, 0], d[:, 1]) < self.nmac_radius]
        else:
            obs = None
            counts, close, nearest = fused.counts, fused.close, fused.nearest
            if timer is not None:
                timer.mark("one-kernel step")
        # metrics of this step's geometry
        self.aircraft_steps += n
        self.enc_counts += metrics.encounter_counts(counts)
        new_nmac = self.nmac.update(metrics.pair_keys(self.ids[close[:, 0]],
                                                      self.ids[close[:, 1]]))
        if self.equipped is not None and close.size:
            both = self.equipped[self.ids[close]].sum(axis=1)       # 2, 1 or 0 equipped
            self.nmac_by_equipage += np.bincount(2 - both, minlength=3)
        # this step as it was observed, before the move (for a recorder: replays)
        self.seen_xy, self.seen_heading, self.seen_close = self.xy, self.heading, close
        if timer is not None:
            timer.mark("metrics")
        # decide, then everyone moves
        advisory, turn_rate = decide(self.cas, obs) if fused is None else \
            (fused.advisory, getattr(fused, "turn_rate", None))
        if self.equipped is not None:    # unequipped flights fly their route: COC
            bare = ~self.equipped[self.ids]
            advisory = np.where(bare, COC, advisory)
            if turn_rate is not None:
                turn_rate = np.where(bare, np.nan, turn_rate)
        issued = int(np.count_nonzero(advisory != COC))
        dropped = 0
        sensed = counts if obs is None or self.surveillance is None else obs.counts
        if self.shared_sensor and issued and sensed[-1] == 0:
            # CASIM's shared sensor holds the newest flight's (empty) observations: all fly
            # COC (which overrides any continuous turn command)
            advisory = np.full_like(advisory, COC)
            dropped = issued
        alerts = issued - dropped
        self.issued_steps += issued
        self.alert_steps += alerts
        if timer is not None:
            timer.mark("decide")
        dist_now = np.hypot(*(dest - self.xy).T)   # Observations.dest_dist
        self.heading = kin.new_headings(self.xy, self.heading, dest, advisory, turn_rate)
        self.xy = kin.move(self.xy, self.heading, speed)
        self.flown = self.flown + speed * kin.dt
        self.prev_dist = dist_now
        dist_after = np.hypot(*(dest - self.xy).T)
        if nearest is None:
            nearest = record.nearest_intruder(obs)
        self.recorder.step(self, advisory, nearest, dist_now, dist_after, self.arrival_radius)
        arrived = dist_after < self.arrival_radius
        if arrived.any():
            self.arrived_flown.append(self.flown[arrived])
            self.arrived_ids.append(self.ids[arrived])
            keep = ~arrived
            self.ids, self.xy, self.heading = self.ids[keep], self.xy[keep], self.heading[keep]
            self.flown, self.prev_dist = self.flown[keep], self.prev_dist[keep]
        info = StepInfo(self.t, n, int(close.shape[0]), new_nmac, alerts, dropped)
        self.t += 1
        if timer is not None:
            timer.mark("steering + arrivals")
        return info

    def run(self, progress: bool = False) -> Airspace:
        """Step to the end, the compiled kernels on `sim.threads` threads meanwhile."""
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(self.threads)
        try:
            return self._run(progress)
        finally:
            numba.set_num_threads(before)

    def _run(self, progress: bool) -> Airspace:
        bar = tqdm(total=self.n_steps, desc=f"airspace {self.cas.name}", unit="step",
                   disable=not progress, leave=False, mininterval=1.0)
        while self.t < self.n_steps:
            info = self.step()
            bar.update(1)
            if progress and self.t % 100 == 0:
                bar.set_postfix(airborne=info.airborne, refresh=False)
        bar.close()
        return self

    def summary(self) -> dict:
        """The metrics of the run so far (the airspace parquet columns, less wall_s)."""
        sim = self.sim
        aircraft_s = self.aircraft_steps * float(sim.dt)
        ids = np.concatenate(self.arrived_ids) if self.arrived_ids else np.empty(0, int)
        flown = np.concatenate(self.arrived_flown) if self.arrived_flown else np.empty(0)
        straight = np.hypot(*(self.traffic.dest[ids] - self.traffic.origin[ids]).T)
        enc = metrics.encounter_distribution(self.enc_counts)
        duration = self.t * float(sim.dt)
        row = {
            "duration_s": duration,
            "nmac_paper": metrics.nmac_paper(self.nmac.pair_steps, aircraft_s),
            "nmac_events_per_fh": metrics.nmac_events_per_fh(self.nmac.events, aircraft_s),
            "route_len_norm": metrics.route_length_norm(flown, straight, sim.arrival_radius),
            "alert_frac": self.alert_steps / self.aircraft_steps if self.aircraft_steps
            else float("nan"),
            "alerts_dropped_frac": 1.0 - self.alert_steps / self.issued_steps
            if self.issued_steps else 0.0,
            "flight_hours": aircraft_s / 3600.0,
            "flights_created": int(self._next),
            "flights_arrived": int(ids.size),
            "mean_airborne": aircraft_s / duration if duration else float("nan"),
            "nmac_pair_steps": int(self.nmac.pair_steps),
            "nmac_events": int(self.nmac.events),
        }
        row.update({name: float(v) for name, v in zip(metrics.ENCOUNTER_BINS, enc, strict=True)})
        row.update(self.recorder.summary())
        if self.equipped is not None:
            row.update({f"nmac_pair_steps_{k}": int(v) for k, v in
                        zip(("equipped", "mixed", "unequipped"), self.nmac_by_equipage,
                            strict=True)})
        return row


def show_progress(cfg) -> bool:
    return bool(cfg.sim.progress) and sys.stderr.isatty()


def run(cfg, cas) -> pd.DataFrame:
    """One airspace run: one row of the airspace columns; with `sim.timeseries.every_s` > 0
    its time series (`dac.sim.record`) is in `df.attrs["timeseries"]`."""
    t0 = time.perf_counter()
    sim = Airspace(cfg, cas).run(progress=show_progress(cfg))
    row = {"cas": cas.name, "rate": float(cfg.rate), "seed": int(cfg.seed)}
    row.update({f"casim_{k}": v if isinstance(v, str) else bool(v)
                for k, v in cfg.sim.casim.items()})
    row.update(sim.summary())
    row["wall_s"] = time.perf_counter() - t0
    df = pd.DataFrame([row])
    series = sim.recorder.series()
    if series is not None:
        series = series.assign(cas=cas.name, rate=float(cfg.rate), seed=int(cfg.seed))
        df.attrs["timeseries"] = series.assign(**{k: row[k] for k in row if
                                                  k.startswith("casim_")})
    return df
