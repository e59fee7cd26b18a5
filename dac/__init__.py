"""dac: collision avoidance for dense unmanned airspace with deep corrections.

A rebuild of Li, Egorov & Kochenderfer (2019) as a reproducible study: a pairwise MDP solved
by value iteration, utility decomposition for many intruders, a DQN-trained correction, and
airspace simulations measured with the paper's metrics.
"""

import os as _os
import sys as _sys

__version__ = "0.1.0"

# numpy's float64 arctan2, arcsin, arctan, exp and log take other code paths on a CPU with
# AVX-512 (numpy's X86_V4 / AVX512_ICL / AVX512_SPR dispatch) and differ in their last bits
# from the AVX2 and baseline paths; the airspace's dense traffic grows one such bit into
# another run (MVP's turn is a numpy arctan2). Turned off before numpy loads, so a seed
# flies the same run on every x86_64 host (docs/reproduce/determinism.md); a process that
# imported numpy first keeps its dispatch, which every result row records (`numpy_avx512`,
# dac.core.provenance).
NUMPY_FEATURES_OFF = "X86_V4 AVX512_ICL AVX512_SPR"
if "numpy" not in _sys.modules:
    _os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", NUMPY_FEATURES_OFF)
