"""Content-addressed cache of expensive artifacts (solved Q tables, trained networks).

An artifact lives at `<root>/<kind>/<hash>.<suffix>`, the hash taken over exactly the config
subtree that determines it. It is built under a file lock (so parallel sweep jobs share one
build), written to a temporary file and renamed (so a crash never leaves a half-written
artifact), and validated on load (a damaged file is rebuilt, not trusted).

Long builds are announced: `announce` prints one line on stderr before a table solve or a
network training starts (what, why, where, and the time expected from conf/measured.yaml),
and `building(note)` records what is being built so the SIGINT handler of `dac.cli.entry`
can say in one line what was stopped and what was kept; `remove_partial_writes` deletes the
temporary files of the writes under way (the handler exits without unwinding).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from filelock import FileLock

from dac.core.config import CONF_DIR

# the last measured wall times of a solve and a training (scaled by `expected_seconds`)
MEASURED = CONF_DIR / "measured.yaml"
# what is being built right now (`building`): the SIGINT handler's one line names it
BUILDING: list = []
# temporary files of the atomic writes under way (`remove_partial_writes`)
_WRITING: set[Path] = set()


def config_hash(key_cfg: dict, length: int = 16) -> str:
    """Stable hex digest of a JSON-serialisable config subtree."""
    text = json.dumps(key_cfg, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def artifact_path(root: str | os.PathLike, kind: str, key_cfg: dict, suffix: str) -> Path:
    """Where the artifact of `kind` for `key_cfg` lives; the key config is stored beside it."""
    return Path(root) / kind / f"{config_hash(key_cfg)}.{suffix.lstrip('.')}"


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to `path`; rename it onto `path` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    _WRITING.add(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        _WRITING.discard(tmp)
        if tmp.exists():
            tmp.unlink()


def remove_partial_writes() -> None:
    """Delete the temporary file of every atomic write under way (for an exit that skips
    their cleanup, as the SIGINT handler's `os._exit` does): nothing half-written is left."""
    for tmp in list(_WRITING):
        with contextlib.suppress(OSError):
            tmp.unlink()


def expected_seconds(kind: str, size: float) -> tuple[float, str]:
    """(seconds expected, where the figure comes from) for a build of `kind` ("solve": `size`
    states; "train": `size` environment steps), linear in the size from the last measured
    figure in conf/measured.yaml."""
    import yaml

    ref = yaml.safe_load(MEASURED.read_text())[kind]
    unit = "states" if kind == "solve" else "steps"
    seconds = float(ref["seconds"]) * float(size) / float(ref[unit])
    return seconds, (f"scaled from the last measured {float(ref['seconds']):g} s for "
                     f"{int(ref[unit]):,} {unit}, conf/measured.yaml")


def format_seconds(s: float) -> str:
    if s < 90:
        return f"{s:.2g} s" if s < 10 else f"{s:.0f} s"
    return f"{s / 60:.1f} min" if s < 5400 else f"{s / 3600:.1f} h"


def announce(what: str, why: str, path, kind: str, size: float, prefix: str = "build") -> str:
    """Print (stderr) and return the one line said before a long build starts: what will be
    built, why, where, and the time `expected_seconds` gives."""
    import sys

    seconds, basis = expected_seconds(kind, size)
    line = (f"[{prefix}] {what}: {why} -> {path}; expected ~{format_seconds(seconds)} "
            f"({basis})")
    print(line, file=sys.stderr, flush=True)
    return line


@contextlib.contextmanager
def building(note) -> Iterator[None]:
    """Record `note` (what is being built and what an interruption keeps: a string, or a
    function giving it when asked) for the block."""
    BUILDING.append(note)
    try:
        yield
    finally:
        BUILDING.remove(note)


def building_now() -> str:
    """What is being built right now (the innermost `building` note), else ""."""
    if not BUILDING:
        return ""
    note = BUILDING[-1]
    return note() if callable(note) else str(note)


def get_or_build(
    path: str | os.PathLike,
    build: Callable[[Path], None],
    is_valid: Callable[[Path], bool],
    key_cfg: dict | None = None,
) -> tuple[Path, bool]:
    """Return `(path, cached)`, building the artifact first if missing or damaged.

    `build(tmp_path)` writes the artifact to the temporary path it is given; `is_valid(path)`
    says whether an existing file can be trusted. The lock makes concurrent callers wait for
    a single build. `key_cfg`, if given, is saved as `<path>.json` so a reader can tell
    what an artifact was built from.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path) + ".lock"):
        if path.exists():
            if is_valid(path):
                return path, True
            path.unlink()
        with atomic_write(path) as tmp:
            build(tmp)
        if key_cfg is not None:
            with atomic_write(path.with_suffix(path.suffix + ".json")) as tmp:
                tmp.write_text(json.dumps(key_cfg, indent=2, sort_keys=True, default=str))
        return path, False
