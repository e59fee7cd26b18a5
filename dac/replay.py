"""`python -m dac.replay [run overrides] [replay.<key>=<value> ...]`: an animation of an
airspace run (or of several CAS side by side on the same traffic).

    python -m dac.replay cas=vicas_multi rate=60 seed=0 replay.start_s=1000 replay.end_s=1300
    python -m dac.replay rate=40 "replay.cas=[vicas_multi,corrected_closest]" replay.out=x.mp4

The run's overrides are validated like every command's (`dac.cli.entry`); the replay settings
(conf/replay.yaml) choose the window, the frame stride, trails, circles and the file. The run
is simulated from t = 0 to the window's end; inside the window every step's aircraft
(positions, headings, advisories) and NMAC pairs are kept (`capture`), then drawn with
reused artists on a cached background (`render`): arrows coloured by advisory, short
trails, optional sensing and NMAC circles, red rings on NMAC pair-steps, the clock and
counts in a corner. Written as mp4 through imageio-ffmpeg, or a GIF (Pillow) where that is
missing; atomically.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from dac.cli import entry
from dac.core.artifacts import atomic_write
from dac.core.config import CONF_DIR, ConfigError, compose, require
from dac.sim.record import Recorder
from dac.table.mdp import COC

REPLAY_CONF = Path(CONF_DIR) / "replay.yaml"
PREFIX = "replay."


@dataclass
class Capture:
    """Every step of the window of one run: what the aircraft were doing at its start."""

    cas: str
    t: list[int] = field(default_factory=list)            # step index
    ids: list[np.ndarray] = field(default_factory=list)   # (n,) sorted traffic ids
    xy: list[np.ndarray] = field(default_factory=list)    # (n, 2) m
    heading: list[np.ndarray] = field(default_factory=list)
    advisory: list[np.ndarray] = field(default_factory=list)
    nmac_xy: list[np.ndarray] = field(default_factory=list)   # (k, 2) pair midpoints, m
    nmac_total: list[int] = field(default_factory=list)   # NMAC pair-steps so far
    locked: list[int] = field(default_factory=list)       # pairs locked now


class CaptureRecorder(Recorder):
    """The run's own recorder, also keeping the steps of [start, end)."""

    def __init__(self, sim_cfg, cas: str, start: int, end: int):
        super().__init__(sim_cfg)
        self.start, self.end = start, end
        self.nmac_radius = float(sim_cfg.nmac_radius)
        self.capture = Capture(cas)

    def step(self, sim, advisory, nearest, dist_before, dist_after, arrival_radius) -> None:
        super().step(sim, advisory, nearest, dist_before, dist_after, arrival_radius)
        if not self.start <= sim.t < self.end:
            return
        c = self.capture
        # the aircraft as this step observed them (before its move) and its NMAC pairs
        xy, close = sim.seen_xy, sim.seen_close
        mid = 0.5 * (xy[close[:, 0]] + xy[close[:, 1]])
        c.t.append(sim.t)
        c.ids.append(sim.ids.copy())
        c.xy.append(xy.copy())
        c.heading.append(sim.seen_heading.copy())
        c.advisory.append(np.asarray(advisory).copy())
        c.nmac_xy.append(mid)
        c.nmac_total.append(int(sim.nmac.pair_steps))
        c.locked.append(self.locks.locked_now())


def validate(cfg, rp) -> None:
    dur = float(cfg.sim.duration_s)
    require(str(cfg.sim.name) == "airspace", "sim", "a replay needs sim=airspace", cfg.sim.name)
    require(0 <= rp.start_s < rp.end_s, "replay.start_s", f"must be in [0, replay.end_s="
            f"{rp.end_s})", rp.start_s)
    require(rp.end_s <= dur, "replay.end_s", f"must be <= sim.duration_s ({dur:g})", rp.end_s)
    require(int(rp.every_steps) >= 1, "replay.every_steps", "must be an integer >= 1",
            rp.every_steps)
    require(rp.fps > 0, "replay.fps", "must be > 0", rp.fps)
    require(rp.trail_s >= 0, "replay.trail_s", "must be >= 0", rp.trail_s)
    require(rp.arrow_m > 0, "replay.arrow_m", "must be > 0", rp.arrow_m)
    require(len(rp.colors) == 6, "replay.colors", "needs 6 colours (SR, WR, MAINTAIN, WL, SL, "
            "COC)", list(rp.colors))
    out = str(rp.out)
    require(not out or out.endswith((".mp4", ".gif")), "replay.out",
            "must end with .mp4 or .gif (or be empty)", out)


def settings(replay_overrides: list[str] = ()):
    """conf/replay.yaml with the `replay.<key>=<value>` overrides applied (an unknown key is
    a ConfigError naming the valid ones)."""
    rp = OmegaConf.load(REPLAY_CONF)
    OmegaConf.set_struct(rp, True)
    for tok in replay_overrides:
        key, _, value = tok.removeprefix(PREFIX).partition("=")
        if key not in rp:
            raise ConfigError(f"replay.{key}: unknown replay setting; valid: "
                              f"{', '.join(rp.keys())}")
        rp[key] = OmegaConf.create(f"v: {value}").v if value else ""
    return rp


def capture(cfg, rp) -> Capture:
    """Simulate `cfg`'s run to the window's end, keeping the window's steps."""
    from dac.cas.base import make_cas
    from dac.sim.airspace import Airspace

    dt = float(cfg.sim.dt)
    rec = CaptureRecorder(cfg.sim, str(cfg.cas.name), int(round(rp.start_s / dt)),
                          int(round(rp.end_s / dt)))
    sim = Airspace(cfg, make_cas(cfg), recorder=rec)
    while sim.t < rec.end:
        sim.step()
    return rec.capture


def _arrows(xy, heading, length):
    """(n, 3, 2) triangles pointing along `heading`, centred on `xy`."""
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    fwd, side = np.hstack([c, s]), np.hstack([-s, c])
    tip = xy + 0.6 * length * fwd
    back = xy - 0.4 * length * fwd
    return np.stack([tip, back + 0.3 * length * side, back - 0.3 * length * side], axis=1)


_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 33)),
                    np.sin(np.linspace(0, 2 * np.pi, 33))], axis=1)


def _circles(xy, r):
    return xy[:, None, :] + r * _CIRCLE[None]


def _trails(cap: Capture, k: int, lags: int):
    """(n, lags + 1, 2) positions of step k's aircraft over the last `lags` steps (where an
    aircraft was not airborne yet, its oldest known position)."""
    ids, xy = cap.ids[k], cap.xy[k]
    out = np.repeat(xy[:, None, :], lags + 1, axis=1)
    for lag in range(1, min(lags, k) + 1):
        prev_ids, prev_xy = cap.ids[k - lag], cap.xy[k - lag]
        if prev_ids.size == 0:
            out[:, lags - lag] = out[:, lags - lag + 1]
            continue
        idx = np.minimum(np.searchsorted(prev_ids, ids), prev_ids.size - 1)
        ok = prev_ids[idx] == ids
        out[:, lags - lag] = np.where(ok[:, None], prev_xy[idx], out[:, lags - lag + 1])
    if k < lags:
        out[:, : lags - k] = out[:, lags - k: lags - k + 1]
    return out


def frame_steps(cap: Capture, every: int) -> list[int]:
    return list(range(0, len(cap.t), int(every)))


def render(captures: list[Capture], cfg, rp, out: Path, titles=None) -> dict:
    """Draw the captures side by side, frame by frame, into `out` (.mp4 or .gif);
    returns {path, frames, render_s, format}."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection

    from dac.analysis.plotting import cas_label

    t0, c0 = time.perf_counter(), time.process_time()
    dt = float(cfg.sim.dt)
    square = float(cfg.sim.square_m)
    colors = np.array([matplotlib.colors.to_rgba(c) for c in rp.colors])
    lags = int(round(float(rp.trail_s) / dt))
    every = int(rp.every_steps)
    n_panels = len(captures)
    fig, axes = plt.subplots(1, n_panels, figsize=(float(rp.panel_in) * n_panels,
                                                   float(rp.panel_in)), dpi=int(rp.dpi),
                             squeeze=False)
    axes = axes[0]
    arts = []
    for ax, cap, title in zip(axes, captures, titles or [None] * n_panels, strict=True):
        ax.set_xlim(0, square)
        ax.set_ylim(0, square)
        ax.set_aspect("equal")
        ax.set_xticks(np.linspace(0, square, 6))
        ax.set_xticklabels([f"{v / 1000:g}" for v in np.linspace(0, square, 6)])
        ax.set_yticks(np.linspace(0, square, 6))
        ax.set_yticklabels([f"{v / 1000:g}" for v in np.linspace(0, square, 6)])
        ax.set_xlabel("x, km")
        ax.set_title(title or f"{cas_label(cap.cas)}, rate {cfg.rate:g}, seed {cfg.seed}",
                     fontsize=10)
        a = {"trail": LineCollection([], colors="0.6", linewidths=0.6, animated=True),
             "arrow": PolyCollection([], animated=True, linewidths=0),
             "nmac": LineCollection([], colors=rp.nmac_color, linewidths=2.0, animated=True),
             "text": ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", ha="left",
                             fontsize=8, family="monospace", animated=True,
                             bbox=dict(boxstyle="round", fc="white", alpha=0.8, lw=0))}
        if rp.sensing_circles:
            a["sense"] = LineCollection([], colors="0.8", linewidths=0.4, animated=True)
        if rp.nmac_circles:
            a["nmac_r"] = LineCollection([], colors="0.5", linewidths=0.4, animated=True)
        for key, art in a.items():
            if key != "text":
                ax.add_collection(art)
        arts.append(a)
    axes[0].set_ylabel("y, km")
    handles = [plt.Line2D([], [], marker="^", ls="", color=c, label=n) for c, n in
               zip(rp.colors, ("SR", "WR", "MAINTAIN", "WL", "SL", "COC"), strict=True)]
    handles.append(plt.Line2D([], [], marker="o", ls="", mfc="none", color=rp.nmac_color,
                              label="NMAC"))
    fig.legend(handles=handles, loc="lower center", ncol=7 if n_panels > 1 else 4,
               fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.1 if n_panels > 1 else 0.12, 1, 0.97))
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    n_frames = min(len(frame_steps(c, every)) for c in captures)
    fmt = _format(out)
    writer = _writer(out, fmt, float(rp.fps), canvas.get_width_height())
    nmac_r = float(cfg.sim.nmac_radius)
    sense_r = float(cfg.sim.sensing_range)
    try:
        for f in range(n_frames):
            canvas.restore_region(background)
            k = f * every
            for ax, cap, a in zip(axes, captures, arts, strict=True):
                xy, adv = cap.xy[k], cap.advisory[k]
                a["trail"].set_segments(_trails(cap, k, lags) if lags and xy.size else [])
                a["arrow"].set_verts(_arrows(xy, cap.heading[k], float(rp.arrow_m)))
                a["arrow"].set_facecolor(colors[adv] if adv.size else "none")
                flash = np.concatenate(cap.nmac_xy[max(k - every + 1, 0): k + 1])
                a["nmac"].set_segments(_circles(flash, 2 * nmac_r) if flash.size else [])
                if "sense" in a:
                    a["sense"].set_segments(_circles(xy, sense_r) if xy.size else [])
                if "nmac_r" in a:
                    a["nmac_r"].set_segments(_circles(xy, nmac_r) if xy.size else [])
                a["text"].set_text(
                    f"t = {cap.t[k] * dt:6.0f} s\nairborne {xy.shape[0]:5d}\n"
                    f"alerting {int(np.count_nonzero(adv != COC)):5d}\n"
                    f"NMAC pair-steps {cap.nmac_total[k]:d}\nlocked pairs {cap.locked[k]:d}")
                for art in a.values():
                    ax.draw_artist(art)
            frame = np.asarray(canvas.buffer_rgba())[..., :3]
            writer(frame)
        writer(None)
        if str(rp.still):
            from PIL import Image

            with atomic_write(rp.still) as tmp:
                Image.fromarray(frame).save(tmp, format="PNG")
    except BaseException:
        writer(None, abort=True)
        raise
    finally:
        plt.close(fig)
    return {"path": str(out), "frames": n_frames, "render_s": time.perf_counter() - t0,
            "render_cpu_s": time.process_time() - c0, "format": fmt}


def _format(out: Path) -> str:
    if out.suffix == ".gif":
        return "gif"
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return "gif"
    return "mp4"


def _writer(out: Path, fmt: str, fps: float, size):
    """A frame sink: call with (h, w, 3) uint8 frames, then with None to finish (the file
    appears, atomically, only then)."""
    ctx = atomic_write(out)
    tmp = ctx.__enter__()
    if fmt == "mp4":
        import imageio_ffmpeg

        gen = imageio_ffmpeg.write_frames(str(tmp), size, fps=fps, codec="libx264",
                                          output_params=["-f", "mp4"], macro_block_size=1,
                                          pix_fmt_out="yuv420p", quality=7)
        gen.send(None)
    frames = []

    def sink(frame, abort=False):
        if frame is not None:
            if fmt == "mp4":
                gen.send(np.ascontiguousarray(frame))
            else:
                frames.append(frame.copy())
            return
        if fmt == "mp4":
            gen.close()
        elif frames and not abort:
            from PIL import Image

            images = [Image.fromarray(f).quantize(colors=64) for f in frames]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=int(round(1000 / fps)), loop=0)
        if abort:
            ctx.__exit__(RuntimeError, RuntimeError("aborted"), None)
        else:
            ctx.__exit__(None, None, None)

    return sink


def default_out(cfg, rp, cas_names) -> Path:
    name = "_".join(cas_names)
    suffix = ".mp4" if _format(Path("x.mp4")) == "mp4" else ".gif"
    return Path(cfg.paths.outputs) / "replay" / (
        f"{name}_rate{cfg.rate:g}_seed{cfg.seed}_{rp.start_s:g}-{rp.end_s:g}s{suffix}")


def missing_artifacts(overrides: list[str]) -> str:
    """Why the run of `overrides` cannot fly without building something first (its Q table
    or correction network is not in the artifact cache); "" when it can."""
    from dac.analysis import results
    from dac.table.vi import table_path

    cfg = compose(list(overrides))
    if results.flies_table(cfg):
        path = table_path(cfg)
        if not path.exists():
            return f"no solved table at {path} (python -m dac.solve)"
    if results.flies_network(cfg):
        from dac.cas.base import make_cas

        try:
            make_cas(compose(list(overrides) + ["cas.train_if_missing=false"]))
        except Exception as err:   # a missing network: the message says how to train it
            return f"{cfg.cas.name}: {' '.join(str(err).split())[:200]}"
    return ""


def replay(overrides: list[str], replay_overrides: list[str] = ()) -> dict:
    """Capture and render; returns render's dict plus capture_s."""
    rp = settings(replay_overrides)
    base = compose(list(overrides))
    validate(base, rp)
    names = [str(c) for c in rp.cas] or [str(base.cas.name)]
    t0 = time.perf_counter()
    caps, cfgs = [], []
    for name in names:
        cfg = compose(list(overrides) + [f"cas={name}"]) if rp.cas else base
        from dac.cli.checks import validate as validate_cfg

        validate_cfg(cfg)
        caps.append(capture(cfg, rp))
        cfgs.append(cfg)
    capture_s = time.perf_counter() - t0
    out = Path(str(rp.out)) if str(rp.out) else default_out(base, rp, names)
    info = render(caps, base, rp, out)
    info["capture_s"] = capture_s
    return info


def main(argv: list[str]) -> dict:
    mine = [a for a in argv if a.startswith(PREFIX)]
    rest = [a for a in argv if not a.startswith(PREFIX)]
    rest = entry.guard(rest, __doc__, "python -m dac.replay")
    rest = [a for a in rest if not a.startswith("-")]
    entry.handle_signals()   # Ctrl-C (a training or a solve under way): one line, no traceback
    try:
        info = replay(rest, mine)
    except ConfigError as err:
        entry.fail(str(err))
    print(f"replay: {info['frames']} frames -> {info['path']} ({info['format']}; run "
          f"{info['capture_s']:.1f} s, render {info['render_s']:.1f} s wall, "
          f"{info['render_cpu_s']:.1f} s CPU)", flush=True)
    return info


def cli(argv: list[str] | None = None) -> dict:
    """The console script `dac-replay`."""
    return main(sys.argv[1:] if argv is None else list(argv))


if __name__ == "__main__":
    cli()
