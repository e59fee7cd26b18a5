"""Guards of the airspace NMAC rate and MVP's summed resolution (docs/reference/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from dac.cas.base import make_cas
from dac.core.config import compose
from dac.sim.airspace import Airspace
from dac.sim.traffic import decide, observe


def test_nmac_paper_is_pair_steps_per_aircraft_second():
    """A short dense No-CAS run, tallied independently by brute force at every step:
    nmac_paper = 1e3 * (pairs closer than the NMAC radius, summed over steps) / aircraft-s
    (SPEC: the paper's "NMAC / flight hour x 1e-3"), not the count of distinct events."""
    cfg = compose(["cas=nocas", "sim=airspace", "sim.duration_s=40", "sim.n_initial=120",
                   "rate=60", "seed=3", "sim.progress=false"])
    sim = Airspace(cfg, make_cas(cfg))
    pair_steps = aircraft_steps = 0
    radius = float(cfg.sim.nmac_radius)
    while sim.t < sim.n_steps:
        sim._take_off()                     # the step's own take-off is then a no-op
        d = np.hypot(*(sim.xy[:, None] - sim.xy[None]).transpose(2, 0, 1))
        pair_steps += int(np.triu(d < radius, k=1).sum())
        aircraft_steps += sim.n
        sim.step()
    row = sim.summary()
    aircraft_s = aircraft_steps * float(cfg.sim.dt)
    assert row["nmac_pair_steps"] == pair_steps
    assert row["nmac_paper"] == pytest.approx(1e3 * pair_steps / aircraft_s, rel=1e-12)
    # the run has pairs staying inside for several steps, so events differ from pair-steps
    assert pair_steps > row["nmac_events"] > 0
    assert row["nmac_events_per_fh"] == pytest.approx(
        row["nmac_events"] / (aircraft_s / 3600.0), rel=1e-12)


def mvp_push(d, u, radius, factor):
    """BlueSky's MVP displacement of the ownship for one pair (worked by hand, no head-on)."""
    t_cpa = -np.dot(d, u) / np.dot(u, u)
    dcpa = d + u * t_cpa
    dabs = np.hypot(*dcpa)
    rho = np.hypot(*d)
    r = radius * factor
    assert r < rho and dabs < rho                  # intruder outside the zone: the erratum
    erratum = np.cos(np.arcsin(r / rho) - np.arcsin(dabs / rho))
    push = r / erratum - dabs
    return -(push / (abs(t_cpa) * dabs)) * dcpa


def test_mvp_sums_the_displacements_of_two_conflicts():
    """Ownship east at 50 m/s; intruders westbound at (900, 60) and (800, -100): both in
    conflict (zone 180 m, entered at 7.3 s and 6.5 s, look-ahead 10 s). Their displacements
    are (0, -14.55) and (0, +11.27) m/s; the sum (0, -3.28) turns the ownship by
    atan2(-3.28, 50) = -3.75 deg in the 1 s step, inside the 10 deg/s limit. Either
    displacement alone would saturate the turn, one each way. Checked on the numpy
    reference (`decide`) and on the compiled kernel (`airspace_step`)."""
    cfg = compose(["cas=mvp", "sim=trajectories"])
    cas = make_cas(cfg)
    xy = np.array([[0.0, 0.0], [900.0, 60.0], [800.0, -100.0]])
    hdg = np.array([0.0, np.pi, np.pi])
    dest = np.array([[5000.0, 0.0], [-5000.0, 60.0], [-5000.0, -100.0]])
    obs = observe(xy, hdg, np.full(3, 50.0), dest, [[0, 1], [0, 2]], both_directions=False)
    adv, rate = decide(cas, obs)
    u = np.array([-100.0, 0.0])
    dv = [mvp_push(np.array(p), u, cas.radius, cas.factor) for p in ([900.0, 60.0],
                                                                      [800.0, -100.0])]
    np.testing.assert_allclose(dv[0], [0.0, -14.55], atol=0.01)
    np.testing.assert_allclose(dv[1], [0.0, 11.27], atol=0.01)
    total = dv[0] + dv[1]
    expect = np.arctan2(total[1], 50.0 + total[0]) / float(cfg.sim.dt)
    assert expect == pytest.approx(np.deg2rad(-3.75), abs=np.deg2rad(0.01))
    assert rate[0] == pytest.approx(expect, rel=1e-9)
    # the compiled kernel the airspace flies (backend=numba: dac.cas.kernels_mvp.mvp_step via
    # MVP.airspace_step), on the same three aircraft: the same summed turn
    fast = make_cas(compose(["cas=mvp", "sim=trajectories", "backend=numba"]))
    step = fast.airspace_step(xy, hdg, np.full(3, 50.0), float(cfg.sim.sensing_range),
                              float(cfg.sim.nmac_radius), ids=np.arange(3), dest=dest)
    assert step is not None
    assert step.advisory[0] == adv[0]
    assert step.turn_rate[0] == pytest.approx(expect, rel=1e-9)
    for one in dv:       # one conflict alone saturates at the largest advisory rate
        alone = np.arctan2(one[1], 50.0 + one[0]) / float(cfg.sim.dt)
        assert abs(alone) > cas.max_turn
