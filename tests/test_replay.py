"""`python -m dac.replay`: the captured window is the run's own, trails by hand, files."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from dac.cas.base import NoCAS
from dac.core.config import ConfigError, compose
from dac.replay import Capture, _trails, capture, replay, settings
from dac.sim.airspace import Airspace

ROOT = Path(__file__).resolve().parent.parent
RUN = ["cas=nocas", "sim=airspace", "rate=20", "sim.duration_s=40", "sim.n_initial=20"]


def test_capture_holds_the_runs_own_steps():
    cfg = compose(RUN)
    cap = capture(cfg, settings(["replay.start_s=10", "replay.end_s=30"]))
    assert cap.t == list(range(10, 30))
    # an independent run of the same config, stepped by hand: the same aircraft at step 20
    sim = Airspace(cfg, NoCAS())
    for _ in range(20):
        sim.step()
    sim._take_off()      # step 20 as its observations saw it: its take-offs airborne
    np.testing.assert_array_equal(cap.ids[10], sim.ids)
    np.testing.assert_allclose(cap.xy[10], sim.xy)
    for _ in range(10):
        sim.step()
    assert cap.nmac_total[-1] == sim.nmac.pair_steps


def test_trails_follow_each_aircraft_by_id():
    # aircraft 5 flies x = 0, 1, 2, 3; aircraft 8 appears at step 2 (x = 10, 11)
    cap = Capture("x")
    for k, (ids, x) in enumerate([([5], [0]), ([5], [1]), ([5, 8], [2, 10]),
                                  ([5, 8], [3, 11])]):
        cap.ids.append(np.array(ids))
        cap.xy.append(np.stack([np.array(x, float), np.zeros(len(x))], axis=1))
        cap.t.append(k)
    tr = _trails(cap, 3, lags=3)
    np.testing.assert_allclose(tr[0, :, 0], [0, 1, 2, 3])
    np.testing.assert_allclose(tr[1, :, 0], [10, 10, 10, 11])   # before take-off: oldest
    tr = _trails(cap, 1, lags=3)
    np.testing.assert_allclose(tr[0, :, 0], [0, 0, 0, 1])


def test_replay_writes_a_gif_and_a_still(tmp_path):
    out, still = tmp_path / "r.gif", tmp_path / "r.png"
    info = replay(RUN + [f"paths.outputs={tmp_path}"],
                  ["replay.end_s=12", "replay.every_steps=3", f"replay.out={out}",
                   f"replay.still={still}", "replay.nmac_circles=true", "replay.dpi=40"])
    assert info["frames"] == 4 and info["format"] == "gif"
    with Image.open(out) as im:
        assert im.n_frames == 4
    assert Image.open(still).size == Image.open(out).size
    assert not list(tmp_path.glob(".*.tmp"))


def test_replay_writes_an_mp4_side_by_side(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    import imageio_ffmpeg

    out = tmp_path / "r.mp4"
    info = replay(RUN, ["replay.end_s=10", f"replay.out={out}", "replay.cas=[nocas,mvp]",
                        "replay.dpi=40"])
    assert info["format"] == "mp4" and info["frames"] == 10
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert meta["size"][0] == 2 * meta["size"][1]   # two square panels side by side
    assert sum(1 for _ in reader) == 10


@pytest.mark.parametrize("extra, message", [
    (["replay.end_s=100"], r"replay.end_s.*sim.duration_s \(40\)"),
    (["replay.start_s=20", "replay.end_s=10"], "replay.start_s"),
    (["replay.speed=2"], "replay.speed: unknown replay setting; valid: start_s, end_s"),
    (["replay.end_s=10", "replay.out=x.avi"], "replay.out"),
])
def test_bad_replay_settings_name_the_key(extra, message):
    with pytest.raises(ConfigError, match=message):
        replay(RUN, extra)


def test_cli_bad_run_override_fails_clearly(tmp_path):
    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path))
    out = subprocess.run([sys.executable, "-m", "dac.replay", "rate=0", "cas=nocas"], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "rate" in out.stderr.strip().splitlines()[-1]
