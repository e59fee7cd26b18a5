"""Cross-check against BlueSky (the `peers` extra): skipped where bluesky is not installed.

BlueSky's compiled detector (CDMETHOD CSTATEBASED) must agree with our closest-approach
geometry on hand-worked pairs and with our detection counts on the same traffic.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

try:
    import bluesky  # noqa: F401
    HAVE_BLUESKY = True
except ImportError:
    HAVE_BLUESKY = False

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not HAVE_BLUESKY, reason="bluesky-simulator not installed "
                       "(pip install -e '.[peers]')"),
]

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "peers" / "bluesky_crosscheck.py"


@pytest.fixture(scope="module")
def cc():
    spec = importlib.util.spec_from_file_location("bluesky_crosscheck", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module   # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_bluesky_detector_on_hand_worked_pairs(cc):
    bs = cc.bluesky_init()
    from bluesky.tools import aero
    from bluesky.traffic.asas import cstatebased
    from bluesky.traffic.asas.statebased import StateBased

    bs.sim.reset()
    bs.stack.stack("DT 1")
    bs.sim.step()
    proj = cc.Projection(52.0, 4.0)
    # A east from (0, 0), B north from (500, -600): t_cpa 11 s, d_cpa 100/sqrt(2) m;
    # C east from (0, 3000), D west from (1000, 3100): t_cpa 10 s, d_cpa 100 m
    xy = np.array([[0, 0], [500, -600], [0, 3000], [1000, 3100]], float)
    lat, lon = proj.latlon(xy)
    alt = 300.0
    bs.traf.cre(["A", "B", "C", "D"], ["EC35"] * 4, lat, lon, np.array([90.0, 0, 90, 270]),
                np.full(4, alt), np.full(4, float(aero.vtas2cas(50.0, alt))))
    args = (bs.traf, bs.traf, np.full(4, 180.0), np.full(4, 300.0), np.full(4, 30.0))
    pairs, _, _, _, _, _, dcpa, tcpa, _ = cstatebased.detect(*args)
    got = dict(zip(pairs, zip(dcpa, tcpa, strict=True), strict=True))
    assert set(got) == {("A", "B"), ("B", "A"), ("C", "D"), ("D", "C")}
    for p in (("A", "B"), ("B", "A")):
        assert got[p][0] == pytest.approx(100 / np.sqrt(2), rel=2e-3)
        assert got[p][1] == pytest.approx(11.0, rel=2e-3)
    for p in (("C", "D"), ("D", "C")):
        assert got[p][0] == pytest.approx(100.0, rel=2e-3)
        assert got[p][1] == pytest.approx(10.0, rel=2e-3)
    # BlueSky 1.1.1's default STATEBASED (the `peers` extra pins 1.1.1): its compiled
    # kwikqdrdist_matrix gives a symmetric bearing matrix, so it sees each of these
    # conflicts from one side only; the reason the cross-check uses CSTATEBASED
    assert set(StateBased().detect(*args)[0]) == {("A", "B"), ("C", "D")}
    bs.traf.reset()


def test_detection_counts_match_bluesky(cc):
    args = cc.parse(["--duration", "300", "--modes", "detect", "--cdmethods", "CSTATEBASED",
                     "--out", "/dev/null"])
    out = cc.crosscheck(args)
    ours, theirs = out["rows"]
    assert ours["conflicts"] > 20 and ours["los"] > 20
    assert ours["flight_hours"] == pytest.approx(theirs["flight_hours"], rel=0.02)
    # the target is 10%; measured 1% here, so 5% guards against small regressions
    assert ours["conflicts_per_fh"] == pytest.approx(theirs["conflicts_per_fh"], rel=0.05)
    assert ours["los_per_fh"] == pytest.approx(theirs["los_per_fh"], rel=0.05)
