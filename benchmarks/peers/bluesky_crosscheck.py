"""Cross-check of our state-based detection and MVP resolution against BlueSky itself.

Both simulators fly the SAME traffic: the flights our airspace draws for (rate, seed)
(`dac.sim.airspace.draw_traffic`: take-off steps, origins, destinations, initial headings),
on one co-altitude layer, at one speed (50 m/s: BlueSky's OpenAP rotorcraft EC35 flies it;
ours runs at the TAS BlueSky reports). Our metres map to lat/lon by a local flat-earth
projection (BlueSky's own `kwikdist` is flat earth too). In BlueSky every aircraft steers at
its destination with LNAV off (its autopilot track set to the destination's bearing each
second, as our COC does) with the bank angle that gives our 10 deg/s turn rate at 50 m/s;
an aircraft within the arrival radius of its destination is deleted, as in ours.

Compared, per flight hour:
 (a) detection only (ours: No CAS with the detector watching; BlueSky: RESO OFF): conflict
     onsets and losses of separation (pairs entering the protected zone), the counts of
     BlueSky's `confpairs_all` / `lospairs_all`;
 (b) MVP on both sides (ours: cas=mvp; BlueSky: RESO MVP, RMETHH HDG, vertical off):
     losses of separation and the normalised route length of arrived flights.
and the wall time of each simulator on the same traffic.

Run (needs the `peers` extra: pip install -e '.[peers]'):
    python benchmarks/peers/bluesky_crosscheck.py                 # defaults below, a few minutes
    python benchmarks/peers/bluesky_crosscheck.py --duration 300  # quick
Writes a JSON summary to <paths.outputs>/crosscheck/bluesky_<rate>_<seed>.json (atomic;
paths.outputs is the config's: $DAC_OUTPUTS, else the project's outputs/).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dac.cas.base import NoCAS
from dac.cas.mvp import mvp_cas
from dac.core.config import compose
from dac.sim import metrics
from dac.sim.airspace import Airspace, draw_traffic
from dac.table.mdp import COC

EARTH_R = 6371000.0   # m, BlueSky's flat-earth radius (bluesky.tools.geo.kwikdist)
NM = 1852.0           # m per nautical mile
G0 = 9.80665          # m/s^2


def bluesky_available() -> bool:
    try:
        import bluesky  # noqa: F401
    except ImportError:
        return False
    return True


def config(args):
    """Our config for the cross-check: a small airspace, all pairs sensed (BlueSky has no
    sensing range), and the mvp CAS's protected zone and look-ahead."""
    return compose([
        "sim=airspace", "cas=mvp", f"rate={args.rate}", f"seed={args.seed}",
        f"sim.duration_s={args.duration}", f"sim.square_m={args.square}",
        f"sim.n_initial={args.n_initial}", f"sim.speed={args.speed}",
        f"sim.sensing_range={2.0 * args.square}", "sim.progress=false", *args.override])


class EventCounter:
    """Onsets of a per-step set of unordered pairs (BlueSky's `confpairs_all` counting)."""

    def __init__(self):
        self.c = metrics.NmacEventCounter()

    def update(self, ids, own, intr, mask):
        keys = metrics.pair_keys(ids[own[mask]], ids[intr[mask]])
        self.c.update(keys)

    @property
    def events(self) -> int:
        return self.c.events


class Watcher:
    """Wraps a CAS: counts conflict and LoS onsets with the mvp detector before deciding."""

    def __init__(self, cas, detector):
        self.cas, self.detector = cas, detector
        self.name = cas.name
        self.conf, self.los = EventCounter(), EventCounter()

    def command(self, obs):
        _, conf = self.detector.detect(obs)
        self.conf.update(obs.ids, obs.own, obs.intruder, conf)
        self.los.update(obs.ids, obs.own, obs.intruder, obs.states[:, 0] < self.detector.radius)
        if hasattr(self.cas, "command"):
            return self.cas.command(obs)
        return self.cas.advise(obs), None

    def advise(self, obs):
        return self.command(obs)[0]

    def airspace_step(self, xy, heading, speed, sensing_range, nmac_radius, ids=None,
                      dest=None):
        """The compiled path (backend=numba): the detector's one-kernel step gives the
        conflict and LoS pairs (and, in MVP mode, the advisories); None on backend=numpy."""
        mvp = self.cas is self.detector
        step = self.detector.airspace_step(xy, heading, speed, sensing_range, nmac_radius,
                                           ids=ids, dest=dest,
                                           resume=None if mvp else "no_conflict")
        if step is None:
            return None
        conf, los = step.conflicts, step.los
        self.conf.update(ids, conf[:, 0], conf[:, 1], np.ones(len(conf), dtype=bool))
        self.los.update(ids, los[:, 0], los[:, 1], np.ones(len(los), dtype=bool))
        if mvp:
            return step
        return step._replace(advisory=np.full(len(xy), COC, dtype=np.int64), turn_rate=None)


@dataclass
class Result:
    sim: str
    mode: str
    conflicts: int
    los: int
    flight_hours: float
    route_len_norm: float
    flights_arrived: int
    wall_s: float

    def per_fh(self) -> dict:
        d = self.__dict__.copy()
        d["conflicts_per_fh"] = self.conflicts / self.flight_hours
        d["los_per_fh"] = self.los / self.flight_hours
        return d


def run_ours(cfg, traffic, mode: str) -> Result:
    detector = mvp_cas(cfg)
    cas = Watcher(NoCAS() if mode == "detect" else detector, detector)
    t0 = time.perf_counter()
    sim = Airspace(cfg, cas, traffic=traffic).run()
    wall = time.perf_counter() - t0
    s = sim.summary()
    name = "ours" if detector.backend == "numba" else "ours[numpy]"   # the path flown
    return Result(name, mode, cas.conf.events, cas.los.events, s["flight_hours"],
                  s["route_len_norm"], s["flights_arrived"], wall)


class Projection:
    """Local flat-earth map of metres (x east, y north) around (lat0, lon0)."""

    def __init__(self, lat0: float, lon0: float):
        self.lat0, self.lon0 = lat0, lon0
        self.k = np.cos(np.radians(lat0))

    def latlon(self, xy):
        xy = np.asarray(xy, dtype=float)
        return (self.lat0 + np.degrees(xy[..., 1] / EARTH_R),
                self.lon0 + np.degrees(xy[..., 0] / (EARTH_R * self.k)))

    def xy(self, lat, lon):
        return np.stack([np.radians(lon - self.lon0) * EARTH_R * self.k,
                         np.radians(lat - self.lat0) * EARTH_R], axis=-1)


def bluesky_init():
    import bluesky as bs
    if getattr(bs, "traf", None) is None:
        bs.init(mode="sim", detached=True)
    return bs


def run_bluesky(cfg, traffic, mode: str, cdmethod: str, args) -> Result:
    """Fly `traffic` in BlueSky (detached, headless) at dt = our step; see the module doc."""
    bs = bluesky_init()
    from bluesky.tools import aero

    sim = cfg.sim
    dt = float(sim.dt)
    bs.sim.reset()
    # cdmethod (e.g. CSTATEBASED) is selected for both modes; RESO OFF is detection only
    rpz = float(cfg.cas.nmac_radius_m) * float(cfg.cas.pz_margin)
    for cmd in [f"DT {dt}", "ASAS ON" if cdmethod == "ON" else f"CDMETHOD {cdmethod}",
                f"ZONER {rpz / NM}", f"DTLOOK {float(cfg.cas.lookahead_s)}",
                f"RFACH {float(cfg.cas.resolution_factor)}",
                "RESO OFF" if mode == "detect" else "RESO MVP", "RMETHH HDG", "RMETHV OFF",
                "PRIORULES OFF"]:
        bs.stack.stack(cmd)
    bs.sim.step()   # process the stack
    proj = Projection(args.lat0, args.lon0)
    alt = args.alt_ft * aero.ft
    cas_ms = float(aero.vtas2cas(float(sim.speed), alt))
    bank = np.arctan(np.deg2rad(float(sim.steering.max_turn_deg_s)) * float(sim.speed) / G0)
    n_steps = int(round(sim.duration_s / dt))
    ids: list[int] = []              # traffic index of each BlueSky aircraft, in order
    nxt = 0
    aircraft_s = 0.0
    arrived_flown, arrived_idx = [], []
    lat_d, lon_d = proj.latlon(traffic.dest)
    t0 = time.perf_counter()
    for t in range(n_steps):
        stop = int(np.searchsorted(traffic.takeoff_step, t, side="right"))
        if stop > nxt:
            new = np.arange(nxt, stop)
            nxt = stop
            lat, lon = proj.latlon(traffic.origin[new])
            hdg = np.mod(90.0 - np.degrees(traffic.heading[new]), 360.0)
            bs.traf.cre([f"F{i}" for i in new], ["EC35"] * new.size, lat, lon, hdg,
                        np.full(new.size, alt), np.full(new.size, cas_ms))
            bs.traf.ap.bankdef[-new.size:] = bank
            ids.extend(int(i) for i in new)
        n = bs.traf.ntraf
        if n:
            idx = np.asarray(ids)
            # COC: the autopilot track at the destination (LNAV off), BlueSky turns to it
            d = proj.xy(lat_d[idx], lon_d[idx]) - proj.xy(bs.traf.lat, bs.traf.lon)
            bs.traf.ap.trk[:] = np.mod(np.degrees(np.arctan2(d[:, 0], d[:, 1])), 360.0)
            bs.traf.ap.tas[:] = float(sim.speed)
            bs.traf.ap.alt[:] = alt
        aircraft_s += n * dt
        bs.sim.step()
        if bs.traf.ntraf:
            idx = np.asarray(ids)
            d = proj.xy(lat_d[idx], lon_d[idx]) - proj.xy(bs.traf.lat, bs.traf.lon)
            arrived = np.hypot(d[:, 0], d[:, 1]) < float(sim.arrival_radius)
            if arrived.any():
                where = np.flatnonzero(arrived)
                arrived_flown.append(bs.traf.distflown[where].copy())
                arrived_idx.append(idx[where])
                bs.traf.delete(where)
                ids = [i for i, a in zip(ids, arrived, strict=True) if not a]
    wall = time.perf_counter() - t0
    flown = np.concatenate(arrived_flown) if arrived_flown else np.empty(0)
    aidx = np.concatenate(arrived_idx) if arrived_idx else np.empty(0, int)
    straight = np.hypot(*(traffic.dest[aidx] - traffic.origin[aidx]).T)
    route = metrics.route_length_norm(flown, straight, float(sim.arrival_radius))
    cd = bs.traf.cd
    res = Result(f"bluesky[{cdmethod}]", mode, len(cd.confpairs_all), len(cd.lospairs_all),
                 aircraft_s / 3600.0, route, int(aidx.size), wall)
    bs.traf.reset()
    return res


def atomic_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=2)
    os.replace(tmp, path)


def crosscheck(args) -> dict:
    cfg = config(args)
    traffic = draw_traffic(cfg.sim, cfg.rate, cfg.seed, int(round(cfg.sim.duration_s /
                                                                  cfg.sim.dt)))
    # load (or compile) our kernels outside the timings, as BlueSky's init is
    warm = Airspace(cfg, mvp_cas(cfg), traffic=traffic)
    for _ in range(5):
        warm.step()
    rows = []
    for mode in args.modes:
        rows.append(run_ours(cfg, traffic, mode).per_fh())
        for method in args.cdmethods:
            rows.append(run_bluesky(cfg, traffic, mode, method, args).per_fh())
    return {"rate": args.rate, "seed": args.seed, "duration_s": args.duration,
            "square_m": args.square, "speed": args.speed, "flights": traffic.n,
            "pz_radius_m": float(cfg.cas.nmac_radius_m) * float(cfg.cas.pz_margin),
            "lookahead_s": float(cfg.cas.lookahead_s), "rows": rows}


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rate", type=float, default=20.0, help="flights / km^2 / h")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=1500.0, help="s")
    p.add_argument("--square", type=float, default=10000.0, help="side of the square, m")
    p.add_argument("--n-initial", type=int, default=20, help="flights in the air at t = 0")
    p.add_argument("--speed", type=float, default=50.0, help="m/s, both simulators")
    p.add_argument("--alt-ft", type=float, default=1000.0, help="the one flight level, ft")
    p.add_argument("--lat0", type=float, default=52.0, help="projection centre, deg")
    p.add_argument("--lon0", type=float, default=4.0, help="projection centre, deg")
    p.add_argument("--modes", nargs="+", default=["detect", "mvp"], choices=["detect", "mvp"])
    p.add_argument("--cdmethods", nargs="+", default=["CSTATEBASED", "STATEBASED"])
    p.add_argument("--override", nargs="*", default=[],
                   help="extra overrides of our config, e.g. cas.resume=route_clear")
    p.add_argument("--out", default=None,
                   help="JSON path (default <paths.outputs>/crosscheck/...: DAC_OUTPUTS)")
    return p.parse_args(argv)


def default_out(args) -> Path:
    """Where the summary goes without --out: under the config's paths.outputs (DAC_OUTPUTS
    honoured; a relative value resolves against the project root, as every command's)."""
    return Path(config(args).paths.outputs) / "crosscheck" / \
        f"bluesky_{args.rate:g}_{args.seed}.json"


def main(argv=None):
    args = parse(argv)
    out = crosscheck(args)
    cols = ("sim", "mode", "conflicts", "conflicts_per_fh", "los", "los_per_fh",
            "route_len_norm", "flights_arrived", "flight_hours", "wall_s")
    print(" | ".join(cols))
    for r in out["rows"]:
        print(" | ".join(f"{r[c]:.3f}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    path = Path(args.out) if args.out else default_out(args)
    atomic_json(path, out)
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
