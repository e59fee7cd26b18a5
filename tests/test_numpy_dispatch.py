"""The numpy code paths a run takes are the same on every x86_64 host: dac turns numpy's
AVX-512 dispatch off before numpy loads (`dac.NUMPY_FEATURES_OFF`), because its float64
arctan2, arcsin, arctan, exp and log differ there in the last bits from the AVX2 and
baseline paths (libm's), and dense traffic grows one bit into another run (an MVP cell at
rate 40 moved from NMAC 12.95 to 12.51 between two hosts; docs/reproduce/determinism.md)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np

from dac.core import provenance

# numpy's float64 functions against libm's (Python's math module, one value at a time)
PROBE = """
import json, math, sys
import {first}
import numpy as np
from dac.core.provenance import code_state
rng = np.random.default_rng(0)
y, x = rng.uniform(-1e4, 1e4, (2, 20000))
a = rng.uniform(-0.99, 0.99, 20000)
same = {{
    "arctan2": bool((np.arctan2(y, x) == [math.atan2(p, q) for p, q in zip(y, x)]).all()),
    "arcsin": bool((np.arcsin(a) == [math.asin(v) for v in a]).all()),
    "exp": bool((np.exp(a * 7) == [math.exp(v * 7) for v in a]).all()),
    "log": bool((np.log(np.abs(x)) == [math.log(abs(v)) for v in x]).all()),
}}
print(json.dumps({{"same": same, "avx512": code_state()["numpy_avx512"]}}))
"""


def _probe(first: str, env: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE.format(first=first)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_process_that_imports_dac_first_runs_numpy_as_libm_and_records_it():
    """Imported first, dac turns the AVX-512 paths off: numpy's arctan2, arcsin, exp and log
    give libm's values bit for bit, and the rows say `numpy_avx512: False`. numpy imported
    first keeps its own dispatch, and `code_state` says whether it has AVX-512 paths on."""
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    pinned = _probe("dac", env)
    assert pinned["avx512"] is False
    assert all(pinned["same"].values()), pinned
    first = _probe("numpy", env)
    if first["avx512"]:       # an AVX-512 host: numpy's own paths differ from libm's there
        assert not all(first["same"].values()), first
    else:                     # a host without: numpy's paths are libm's anyway
        assert all(first["same"].values()), first


def test_this_test_process_runs_the_pinned_paths():
    """The suite itself (conftest imports dac before numpy) flies what the commands fly."""
    assert provenance.code_state()["numpy_avx512"] is False
    y, x = np.array([0.3, -2.0, 1e-3]), np.array([1.0, 0.5, -7.0])
    assert list(np.arctan2(y, x)) == [math.atan2(p, q) for p, q in zip(y, x, strict=True)]
