"""Guards of the `mvp` CAS: the route_clear resume rule on both backends, the `resume`
override of the compiled step, the head-on threshold, input dtypes and the backend default."""

from __future__ import annotations

import numpy as np
import pytest

from dac.cas.mvp import closest_approach, mvp_cas, mvp_displacement
from dac.core.config import compose
from dac.sim.traffic import observe, sense_pairs
from dac.table.mdp import ACTION_NAMES, COC

RANGE, NMAC = 1000.0, 150.0

# Route-clear geometry, worked by hand (zone 180 m, look-ahead 10 s, 50 m/s each):
# A at (0, 0) flies north with its destination due east (5 km); B at (800, 0) flies west
# towards its destination at (-5 km, 0). Now: B relative to A is (800, 0) moving (-50, -50),
# CPA at 8 s, 566 m away: no conflict (for B, likewise). A turned onto its destination
# bearing (east) meets B head-on: CPA 0 m at 8 s, a conflict. So route_clear holds A's
# heading (MAINTAIN) and gives B COC; A turned the other way (west) would fly alongside B
# at 800 m, clear, so a sign error in the destination offset gives A COC.
ROUTE_XY = np.array([[0.0, 0.0], [800.0, 0.0]])
ROUTE_HEADING = np.array([np.pi / 2, np.pi])
ROUTE_DEST = np.array([[5000.0, 0.0], [-5000.0, 0.0]])
SPEED = np.full(2, 50.0)


def _cas(resume, backend):
    return mvp_cas(compose(["cas=mvp", f"cas.resume={resume}", f"backend={backend}"]))


def _compiled(cas, **kw):
    return cas.airspace_step(ROUTE_XY, ROUTE_HEADING, SPEED, RANGE, NMAC, ids=np.arange(2),
                             dest=ROUTE_DEST, **kw)


def test_route_clear_holds_when_the_destination_heading_is_in_conflict_compiled():
    """Compiled step: A (not in conflict now, in conflict on its destination bearing) holds
    its heading, B (clear either way) gets COC; no_conflict gives both COC."""
    step = _compiled(_cas("route_clear", "numba"))
    assert ACTION_NAMES[step.advisory[0]] == "MAINTAIN" and step.turn_rate[0] == 0.0
    assert step.advisory[1] == COC
    assert (_compiled(_cas("no_conflict", "numba")).advisory == COC).all()


def test_route_clear_holds_when_the_destination_heading_is_in_conflict_numpy():
    """The reference path (`MVP.command`, detection with the destination heading offset):
    same hand-worked outcome as the compiled step."""
    obs = observe(ROUTE_XY, ROUTE_HEADING, SPEED, ROUTE_DEST, sense_pairs(ROUTE_XY, RANGE),
                  ids=np.arange(2))
    advisory, rate = _cas("route_clear", "numpy").command(obs)
    assert ACTION_NAMES[advisory[0]] == "MAINTAIN" and rate[0] == 0.0
    assert advisory[1] == COC
    assert (_cas("no_conflict", "numpy").command(obs)[0] == COC).all()


def test_airspace_step_resume_argument_overrides_the_cas_rule():
    """`resume=` (bluesky_crosscheck's detector passes "no_conflict") replaces the CAS's own
    rule for that call, either way round."""
    held = _compiled(_cas("no_conflict", "numba"), resume="route_clear")
    assert ACTION_NAMES[held.advisory[0]] == "MAINTAIN" and held.advisory[1] == COC
    free = _compiled(_cas("route_clear", "numba"), resume="no_conflict")
    assert (free.advisory == COC).all()


def test_headon_fallback_applies_at_exactly_the_threshold():
    """d = (1000, 10), u = (-100, 0): t_cpa = 10 s and d_cpa = 10 m exactly, the head-on
    threshold (d_cpa <= headon_dcpa). The push is then perpendicular to the line of sight,
    to the left (as just inside the threshold), not along the true miss vector (0, 10),
    which would turn the ownship right."""
    u = np.array([[-100.0, 0.0]])
    cpa = closest_approach(np.array([[1000.0, 10.0]]), u, 180.0)
    assert cpa.t_cpa[0] == 10.0 and cpa.d_cpa[0] == 10.0
    dv = mvp_displacement(cpa, 180.0, 1.05, 10.0, 1.0)[0]
    assert dv[1] > 0.0                                        # turns left
    assert abs(np.dot(dv, [1000.0, 10.0])) < 1e-9 * np.hypot(*dv) * 1000.0  # _|_ LOS
    inside = mvp_displacement(closest_approach(np.array([[1000.0, 9.0]]), u, 180.0),
                              180.0, 1.05, 10.0, 1.0)[0]
    np.testing.assert_allclose(dv, inside, atol=0.05)         # same branch as inside


def test_compiled_step_takes_float32_headings_as_float64():
    """Headings are converted to float64 before the kernel: float32 headings give exactly
    the result of the same values upcast (a two-conflict encounter, so turn rates are
    finite and sensitive to the heading's cos/sin)."""
    cas = _cas("past_cpa", "numba")
    xy = np.array([[0.0, 0.0], [900.0, 60.0], [800.0, -100.0]])
    hdg32 = np.array([0.1, np.pi + 0.1, np.pi + 0.1], dtype=np.float32)
    dest = np.array([[5000.0, 0.0], [-5000.0, 60.0], [-5000.0, -100.0]])
    runs = []
    for hdg in (hdg32, hdg32.astype(np.float64)):
        cas.reset()
        runs.append(cas.airspace_step(xy, hdg, np.full(3, 50.0), RANGE, NMAC, dest=dest))
    assert np.isfinite(runs[1].turn_rate).any()
    np.testing.assert_array_equal(runs[0].advisory, runs[1].advisory)
    np.testing.assert_array_equal(runs[0].turn_rate, runs[1].turn_rate)


def test_missing_backend_key_defaults_to_numba():
    """A config without the top-level `backend` key (`~backend`) builds the compiled-step
    CAS, not a ConfigError."""
    cfg = compose(["cas=mvp", "~backend"])
    assert "backend" not in cfg
    cas = mvp_cas(cfg)
    assert cas.backend == "numba"
    assert _compiled(cas) is not None


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_backend_key_is_honoured(backend):
    """The `backend` key picks the path: the compiled step exists on numba only."""
    assert (_compiled(_cas("past_cpa", backend)) is None) == (backend == "numpy")


@pytest.mark.parametrize("key, value, expected", [
    ("variant", "bogus", r"^cas\.variant='bogus': must be one of continuous, quantised$"),
    ("resume", "bogus",
     r"^cas\.resume='bogus': must be one of past_cpa, route_clear, no_conflict$"),
    ("step_version", "2", r"^cas\.step_version=2: must be 1 \(")])
def test_bad_cas_key_names_the_key_the_value_and_the_choices(key, value, expected):
    """`mvp_cas` rejects a bad `cas.variant`, `cas.resume` or `cas.step_version` with a
    ConfigError naming the dotted key, the value given and what is allowed."""
    from dac.core.config import ConfigError

    with pytest.raises(ConfigError, match=expected):
        mvp_cas(compose(["cas=mvp", f"cas.{key}={value}"]))


def test_coincident_pair_gives_no_push_and_no_warning():
    """Two aircraft at the same point (rho = 0, head-on fallback with a zero line of sight):
    the displacement is zero, and the divisions by rho raise no RuntimeWarning."""
    import warnings

    cpa = closest_approach(np.array([[0.0, 0.0]]), np.array([[-100.0, 0.0]]), 180.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dv = mvp_displacement(cpa, 180.0, 1.05, 10.0, 1.0)
    np.testing.assert_array_equal(dv, 0.0)


def test_past_cpa_releases_a_diverging_pair_exactly_at_the_zone_edge():
    """past_cpa: a pair in conflict (A east, B 220 m north flying south), then one step later
    exactly on the zone edge (rho = R = 180 m), diverging (B flies north) and not bouncing
    (headings 90 deg apart): a loss of separation is strictly inside R (BlueSky's
    `dist < rpz`), so both resume (COC), on the reference path and in the compiled step."""
    dest = np.array([[5000.0, 0.0], [0.0, 5000.0]])
    steps = [(np.array([[0.0, 0.0], [0.0, 220.0]]), np.array([0.0, -np.pi / 2])),
             (np.array([[0.0, 0.0], [0.0, 180.0]]), np.array([0.0, np.pi / 2]))]
    ref = _cas("past_cpa", "numpy")
    assert ref.radius == 180.0
    fused = _cas("past_cpa", "numba")
    for k, (xy, hdg) in enumerate(steps):
        obs = observe(xy, hdg, SPEED, dest, sense_pairs(xy, RANGE), ids=np.arange(2))
        if k == 1:
            assert (obs.states[:, 0] == 180.0).all()
            assert not ref.detect(obs)[1].any()                  # no conflict now
        advisory = ref.command(obs)[0]
        compiled = fused.airspace_step(xy, hdg, SPEED, RANGE, NMAC, ids=np.arange(2),
                                       dest=dest).advisory
        assert (advisory != COC).all() if k == 0 else (advisory == COC).all()
        np.testing.assert_array_equal(advisory, compiled)


def test_compiled_step_takes_big_endian_positions():
    """Positions in another byte order (e.g. read from a big-endian file) are converted to
    native float64 before the kernel: the same step as the native array."""
    cas = _cas("past_cpa", "numba")
    xy = np.array([[0.1, 0.2], [900.3, 60.7], [800.9, -100.3]])
    hdg = np.array([0.1, np.pi + 0.1, np.pi + 0.1])
    dest = np.array([[5000.0, 0.0], [-5000.0, 60.0], [-5000.0, -100.0]])
    runs = []
    for pos in (xy.astype(">f8"), xy):
        cas.reset()
        runs.append(cas.airspace_step(pos, hdg, np.full(3, 50.0), RANGE, NMAC, dest=dest))
    assert (runs[1].advisory != COC).any()
    np.testing.assert_array_equal(runs[0].advisory, runs[1].advisory)
    np.testing.assert_array_equal(runs[0].turn_rate, runs[1].turn_rate)
