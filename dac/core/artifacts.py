"""Content-addressed cache of expensive artifacts (solved Q tables, trained networks).

An artifact lives at `<root>/<kind>/<hash>.<suffix>`, the hash taken over exactly the config
subtree that determines it. It is built under a file lock (so parallel sweep jobs share one
build), written to a temporary file and renamed (so a crash never leaves a half-written
artifact), and validated on load (a damaged file is rebuilt, not trusted).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from filelock import FileLock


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
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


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
