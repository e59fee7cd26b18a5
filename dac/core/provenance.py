"""Which code flew a result: the checkout's commit, whether its code differed from that commit,
and the package version. Every result row carries them as columns (`PROVENANCE_COLUMNS`);
they are not part of any key, so a cached cell still resumes after a commit that changes no
result, and a report can say when one table mixes code states (`dac.analysis.summary`)."""

from __future__ import annotations

import subprocess
from functools import lru_cache

from dac import NUMPY_FEATURES_OFF, __version__
from dac.core.config import PROJECT_ROOT

PROVENANCE_COLUMNS = ("code_commit", "code_dirty", "dac_version", "numpy_avx512")
# what "the code" is: a change under these paths (tracked or new) marks the state dirty
CODE_PATHS = ("dac", "conf", "hydra_plugins", "pyproject.toml")
UNKNOWN = "unknown"   # no git checkout (an installed copy, a worker without git)


def _git(root, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                             text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout if out.returncode == 0 else None


def read_code_state(root) -> dict:
    """{code_commit, code_dirty, dac_version} of the checkout at `root`: the commit of HEAD
    ("unknown" outside a git checkout) and whether any of `CODE_PATHS` differs from it
    (modified, staged or untracked; ignored files such as caches do not count)."""
    commit = (_git(root, "rev-parse", "HEAD") or "").strip() or UNKNOWN
    status = _git(root, "status", "--porcelain", "--", *CODE_PATHS) if commit != UNKNOWN else None
    return {"code_commit": commit, "code_dirty": bool(status and status.strip()),
            "dac_version": __version__}


def numpy_avx512() -> bool:
    """Whether this process's numpy runs its AVX-512 code paths (`dac.NUMPY_FEATURES_OFF`
    turns them off when dac is imported before numpy): rows flown with them on may differ
    in their last bits, then in their numbers, from rows flown on other hosts."""
    from numpy._core._multiarray_umath import __cpu_features__

    # the pinned groups, and numpy's name before 2.3 for the first of them
    return any(__cpu_features__.get(f, False)
               for f in (*NUMPY_FEATURES_OFF.split(), "AVX512_SKX"))


@lru_cache(maxsize=1)
def code_state() -> dict:
    """`read_code_state` of this process's own checkout, read once per process, and whether
    its numpy runs AVX-512 code paths (`numpy_avx512`)."""
    return {**read_code_state(PROJECT_ROOT), "numpy_avx512": numpy_avx512()}
