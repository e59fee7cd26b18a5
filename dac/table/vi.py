"""Value iteration on the pairwise MDP and the solved Q table ("VICAS").

The transition of each action is built once as a sparse matrix over grid states (chunks of
states at a time, so the build fits in memory); the terminal state is absorbing with value 0
(COC costs nothing there), so its column is dropped and rows that leave the grid are
sub-stochastic. A sweep is then one sparse matrix-vector product for all actions at once:
`Q = R + gamma * T @ max_a Q`.
"""

from __future__ import annotations

import json
import mmap
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm.auto import tqdm

from dac.core.artifacts import announce, artifact_path, building, get_or_build
from dac.core.config import (
    NAME_KEYS,
    NON_RESULT_KEYS,
    ConfigError,
    compose,
    require,
    subtree,
    without,
)
from dac.table.grid import Grid
from dac.table.mdp import COC, N_ACTIONS, PairwiseModel

if TYPE_CHECKING:
    import scipy.sparse as sp

# bump when a change to the model's code changes the solved table, so old caches are not reused
MODEL_VERSION = 2


BACKENDS = ("numba", "numpy")


def _no_bar(progress: bool) -> bool | None:
    """tqdm's `disable` for a bar wanted when `progress`: None (tqdm shows it only where its
    stream, stderr, is a terminal: never in a piped log), else True."""
    return None if progress else True


def check_backend(backend: str) -> str:
    """`backend` config key: "numba" (compiled kernels, `dac.table.kernels`) or "numpy"
    (reference)."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend={backend!r}: must be one of {', '.join(BACKENDS)}")
    return backend


# storage of the Q table for lookups (`cas.q_dtype`): float64 (the solved values, the
# default) or float32 (half the bytes; the interpolation weights and sums stay float64)
Q_DTYPES = ("float64", "float32")


def check_q_dtype(q_dtype: str) -> str:
    """`cas.q_dtype` config key: "float64" (the default) or "float32"."""
    if q_dtype not in Q_DTYPES:
        raise ConfigError(f"cas.q_dtype={q_dtype!r}: must be one of {', '.join(Q_DTYPES)}")
    return q_dtype


def table_key(mdp_cfg: dict) -> dict:
    """The part of the mdp config that determines the table (what its artifact is keyed by)."""
    key = without(mdp_cfg, NON_RESULT_KEYS + NAME_KEYS, "mdp")
    key["model_version"] = MODEL_VERSION
    return key


def build_transition(grid: Grid, model: PairwiseModel, chunk_states: int = 16384,
                     progress: bool = True, backend: str = "numba", threads: int = 1
                     ) -> sp.csr_matrix:
    """Sparse transition (6 * n, n): row `a * n + s` holds P(s' | s, a) over grid states.

    backend "numba": the compiled `dac.table.kernels.transition_rows` (successors, weights and the
    merged rows in one pass per state; chunks on `threads` threads); "numpy": the reference.
    """
    import scipy.sparse as sp  # here: a simulation job without a solve skips it

    check_backend(backend)
    if backend == "numpy":
        return _build_transition_numpy(grid, model, chunk_states, progress)
    from dac.table.kernels import axis_arrays, transition_rows

    n = grid.n_states
    states = grid.states()
    axes = axis_arrays(grid)
    off = model.sigma_offsets
    tasks = []
    for action in range(N_ACTIONS):
        if action == COC:
            turn = np.sign(off[:, 0]) * model.coc_turn
        else:
            turn = model.turn_rates[action] + off[:, 0]
        for start in range(0, n, chunk_states):
            tasks.append((turn, start))

    def run(task):
        turn, start = task
        return transition_rows(states[start:start + chunk_states], turn, off,
                               model.sigma_weights, model.dt, model.rho_max, *axes, n)

    bar = tqdm(total=len(tasks), desc="build T", unit="chunk", disable=_no_bar(progress),
               leave=False)
    parts = []
    with ThreadPoolExecutor(max(1, threads)) as pool:
        for part in pool.map(run, tasks):   # in task order: rows stay a * n + s
            parts.append(part)
            bar.update(1)
    bar.close()
    sizes = np.array([p[1].shape[0] for p in parts], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    indptr = np.concatenate([p[0][:-1] + o for p, o in zip(parts, offsets[:-1], strict=True)]
                            + [offsets[-1:]])
    # the pieces are copied into the matrix's arrays on the pool's threads (a copy is mostly
    # first-touch page faults here, which threads take side by side)
    indices = mapped_empty(offsets[-1], np.int32)
    data = mapped_empty(offsets[-1], np.float64)

    def place(k):
        lo, hi = offsets[k], offsets[k + 1]
        np.copyto(indices[lo:hi], parts[k][1])
        np.copyto(data[lo:hi], parts[k][2])
        parts[k] = None   # frees the piece's scratch as soon as it is placed

    with ThreadPoolExecutor(max(1, threads)) as pool:
        list(pool.map(place, range(len(parts))))
    return sp.csr_matrix((data, indices, indptr), shape=(N_ACTIONS * n, n), copy=False)


def mapped_empty(n: int, dtype) -> np.ndarray:
    """An uninitialised (n,) array in an anonymous private mapping of its own (where the
    platform has MAP_ANONYMOUS; elsewhere `np.empty`): ordinary pages, faulted in at first
    touch, without the transparent huge pages numpy asks for on large arrays.

    Why: where the kernel compacts memory for a huge page at its first touch (THP `defrag`
    = madvise, the common default), filling the transition's 800 MB in numpy's arrays took
    0.15-11 s on the project machine against 0.3 s in a plain mapping, and the sweeps over
    them ran no faster (docs/changelog.md). The array keeps its mapping alive.
    """
    anonymous = getattr(mmap, "MAP_ANONYMOUS", None)
    nbytes = int(n) * np.dtype(dtype).itemsize
    if anonymous is None or nbytes == 0:
        return np.empty(n, dtype=dtype)
    mapping = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | anonymous)
    return np.frombuffer(mapping, dtype=dtype, count=n)


def _build_transition_numpy(grid: Grid, model: PairwiseModel, chunk_states: int,
                            progress: bool) -> sp.csr_matrix:
    """The reference build: numpy successors and `Grid.interpolants`, scipy merges rows."""
    import scipy.sparse as sp  # here: a simulation job without a solve skips it

    n = grid.n_states
    states = grid.states()
    starts = range(0, n, chunk_states)
    blocks = []
    bar = tqdm(total=N_ACTIONS * n, desc="build T", unit="state", disable=_no_bar(progress),
               unit_scale=True, leave=False)
    for action in range(N_ACTIONS):
        for start in starts:
            chunk = states[start:start + chunk_states]
            m = chunk.shape[0]
            nxt, terminal = model.next_states(chunk, action)
            # one sigma point at a time, so axes a sigma point leaves on a node add no
            # vertices (the nominal point keeps both speeds on their nodes, for instance)
            idx_parts, w_parts = [], []
            for k in range(nxt.shape[1]):
                idx, w = grid.interpolants(nxt[:, k], prune=True)
                w *= model.sigma_weights[k] * ~terminal[:, k, None]
                idx_parts.append(idx)
                w_parts.append(w)
            idx, w = np.hstack(idx_parts), np.hstack(w_parts)
            # merging repeated vertices and dropping zero weights leaves the sparse row
            per_row = idx.shape[1]
            block = sp.csr_matrix(
                (w.ravel(), idx.ravel(), np.arange(0, m * per_row + 1, per_row)), shape=(m, n))
            block.sum_duplicates()
            block.eliminate_zeros()
            blocks.append(block)
            bar.update(m)
    bar.close()
    T = sp.vstack(blocks, format="csr")
    if T.indices.dtype != np.int32 and T.nnz < np.iinfo(np.int32).max:
        T.indices = T.indices.astype(np.int32)
        T.indptr = T.indptr.astype(np.int64)
    return T


def row_block(T: sp.csr_matrix, lo: int, hi: int) -> sp.csr_matrix:
    """Rows lo:hi of a CSR matrix as a view on its arrays (no copy)."""
    import scipy.sparse as sp  # here: a simulation job without a solve skips it

    start, stop = T.indptr[lo], T.indptr[hi]
    return sp.csr_matrix((T.data[start:stop], T.indices[start:stop], T.indptr[lo:hi + 1] - start),
                         shape=(hi - lo, T.shape[1]), copy=False)


@dataclass
class SolveStats:
    sweeps: int
    residual: float
    solve_s: float
    sweep_s: float
    residuals: list = field(default_factory=list)


def value_iteration(T: sp.csr_matrix, R: np.ndarray, discount: float, tolerance: float,
                    max_sweeps: int, progress: bool = True, threads: int = 1,
                    backend: str = "numba") -> tuple[np.ndarray, SolveStats]:
    """Synchronous sweeps `Q <- R + discount * T @ max_a Q` from Q = 0.

    `R` is (6, n); returns Q (6, n) and the sweep statistics. Stops when the largest change
    of Q in a sweep falls below `tolerance` or after `max_sweeps` sweeps. With `threads` > 1
    the states are split into blocks swept in parallel. backend "numba": the fused
    `dac.table.kernels.bellman_sweep` (one pass over T a sweep); "numpy": the reference, scipy's
    product and numpy's reductions. Both give the same Q bit for bit (tests/test_kernels.py).
    """
    check_backend(backend)
    n = R.shape[1]
    pool = ThreadPoolExecutor(threads) if threads > 1 else None
    if backend == "numba":
        from dac.table.kernels import bellman_sweep

        R = np.ascontiguousarray(R, dtype=np.float64)
        # blocks of about equal nonzeros (the sweep's work), not of equal state counts
        blocks = max(1, threads)
        work = np.cumsum(np.diff(T.indptr).reshape(N_ACTIONS, n).sum(axis=0))
        targets = work[-1] * np.arange(1, blocks) / blocks
        edges = np.concatenate([[0], np.searchsorted(work, targets), [n]]).astype(np.int64)
        spans = list(zip(edges[:-1], edges[1:], strict=True))
        buffers = [np.zeros_like(R), np.zeros(n)], [np.empty_like(R), np.empty(n)]

        def sweep(k, Q):   # Q is buffers[k % 2]'s q: the sweeps alternate two buffers
            (q, v), (q_out, v_out) = buffers[k % 2], buffers[(k + 1) % 2]
            args = (T.indptr, T.indices, T.data, R, q, v, discount, q_out, v_out)
            if pool is None:
                return bellman_sweep(*args, 0, n), q_out
            return max(pool.map(lambda span: bellman_sweep(*args, *span), spans)), q_out
    else:
        bounds = np.linspace(0, T.shape[0], threads + 1).astype(int)
        blocks = [row_block(T, lo, hi) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]

        def apply(V):
            if pool is None:
                return T @ V
            return np.concatenate(list(pool.map(lambda block: block @ V, blocks)))

        def sweep(k, Q):
            Q_new = R + discount * apply(Q.max(axis=0)).reshape(N_ACTIONS, n)
            return float(np.max(np.abs(Q_new - Q))), Q_new

    Q = np.zeros_like(R)
    residual = np.inf
    residuals = []
    t0 = time.perf_counter()
    bar = tqdm(total=max_sweeps, desc="value iteration", unit="sweep", disable=_no_bar(progress),
               leave=False)
    sweeps = 0
    while sweeps < max_sweeps:
        residual, Q = sweep(sweeps, Q)
        residual = float(residual)
        sweeps += 1
        residuals.append(residual)
        bar.update(1)
        bar.set_postfix(residual=f"{residual:.2e}", refresh=False)
        if residual < tolerance:
            break
    bar.close()
    if pool is not None:
        pool.shutdown()
    solve_s = time.perf_counter() - t0
    return Q, SolveStats(sweeps, residual, solve_s, solve_s / max(sweeps, 1), residuals)


class QTable:
    """A solved pairwise Q table with vectorised lookups at continuous states.

    `backend` picks how lookups are computed: "numba" (one compiled pass per state, no
    (states x vertices x actions) temporary) or "numpy" (the reference: `Grid.interpolants`,
    a gather and an einsum). Both give the same rows up to float rounding.

    `q_dtype` ("float64" or "float32", the `cas.q_dtype` key) is how the table is stored for
    lookups: "float64" keeps `q` as given (the default, unchanged); "float32" keeps a float32
    copy only (every stored value rounded to nearest, so within 2^-24 of its magnitude);
    the weights, the weighted sums, the fusion and the returned rows stay float64.
    """

    def __init__(self, grid: Grid, model: PairwiseModel, q: np.ndarray, meta: dict | None = None,
                 backend: str = "numba", q_dtype: str = "float64"):
        require(q.shape == (grid.n_states, N_ACTIONS), "q", "table shape does not match the grid",
                q.shape)
        self.backend = check_backend(backend)
        self.q_dtype = check_q_dtype(q_dtype)
        self.grid = grid
        self.model = model
        if q_dtype == "float32":
            q = np.ascontiguousarray(q, dtype=np.float32)
        self.q = q                      # (n_states, 6)
        # the absorbing state is worth 0 (COC is free there), so its Q is its one-step reward
        self.q_terminal = model.terminal_reward()
        self.meta = meta or {}
        self._speed_cache: dict = {}  # (v_own node, v_int node) -> (3-axis grid, its Q)
        self._speed_nodes: dict = {}  # (v_own, v_int) m/s -> their node pair, None if off a node
        # grid shape -> the kernels' per-axis arrays; ("floors", id(q)) -> (q, its row floors)
        self._axes_cache: dict = {}

    @property
    def turn_rates(self) -> np.ndarray:
        """(5,) advisory turn rates, rad/s, of SR..SL."""
        return self.model.turn_rates

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """Q rows (n, 6) at continuous states (n, 5) [m, rad, rad, m/s, m/s]."""
        states = np.asarray(states, dtype=float).reshape(-1, 5)
        sub = self._speed_slice(states)
        if self.backend == "numba":
            from dac.table.kernels import q_rows

            grid, q = sub if sub is not None else (self.grid, self.q)
            return q_rows(np.ascontiguousarray(states), q, *self._axes(grid),
                          self.grid.rho_max, self.q_terminal)
        if sub is not None:
            # every state flies the same node speeds: interpolate over (rho, theta, psi) in
            # the small contiguous sub-table of those speeds (cache-resident, 4x fewer bytes)
            grid3, q3 = sub
            idx, w = grid3.interpolants(states[:, :3], prune=True)
            out = np.einsum("mk,mka->ma", w, q3[idx])
        else:
            # pruned: axes every state sits on a node of add no vertices
            idx, w = self.grid.interpolants(states, prune=True)
            out = np.einsum("mk,mka->ma", w, self.q[idx])
        beyond = states[:, 0] > self.grid.rho_max
        out[beyond] = self.q_terminal
        return out

    def _axes(self, grid: Grid) -> tuple:
        from dac.table.kernels import axis_arrays

        key = grid.shape
        if key not in self._axes_cache:
            self._axes_cache[key] = axis_arrays(grid)
        return self._axes_cache[key]

    def fused_advice(self, states: np.ndarray, starts: np.ndarray, counts: np.ndarray,
                     fusion: str) -> tuple[np.ndarray, np.ndarray]:
        """Compiled lookup + per-ownship fusion + argmax: (fused Q (n, 6), advisory (n,)).

        The pairs of aircraft i are rows starts[i]:starts[i] + counts[i] of `states` (m, 5);
        `fusion` is "min", "sum" or "closest" (see `dac.cas.base.TableCAS`).
        """
        from dac.table.kernels import FUSION_CODES, fused_advice

        states = np.ascontiguousarray(states, dtype=float).reshape(-1, 5)
        sub = self._speed_slice(states)
        grid, q = sub if sub is not None else (self.grid, self.q)
        return fused_advice(states, np.asarray(starts, dtype=np.int64),
                            np.asarray(counts, dtype=np.int64), q, *self._axes(grid),
                            self.grid.rho_max, self.q_terminal, FUSION_CODES[fusion], COC)

    def airspace_advice(self, xy, heading, speed, sensing_range: float, nmac_radius: float,
                        fusion: str, skip: bool = True, with_rows: bool = False,
                        threads: int | None = None):
        """A table CAS's whole airspace step in one compiled kernel
        (`dac.table.kernels_airspace.airspace_advice`): (counts (n,), close pairs (k, 2),
        fused Q (n, 6), advisory (n,), nearest sensed intruder (n,), -1 for none) for
        aircraft at xy (n, 2) m, heading (n,) rad, speed (n,) m/s. The min fusion skips
        intruders that cannot lower the min (`skip=False`: it interpolates every row; the
        same result bit for bit); `with_rows` adds the rows each aircraft interpolated.
        `threads`: numba threads to share the ownships among (None: numba's current count;
        the same result whatever the count)."""
        import numba

        from dac.table.kernels import FUSION_CODES
        from dac.table.kernels_airspace import airspace_advice, row_floors

        xy = np.ascontiguousarray(xy, dtype=np.float64)
        speed = np.ascontiguousarray(speed, dtype=np.float64)
        probe = np.zeros((1 if speed.size and (speed == speed[0]).all() else 0, 5))
        probe[:, 3:] = speed[:1, None]
        sub = self._speed_slice(probe)   # every pair flies the same node speeds
        grid, q = sub if sub is not None else (self.grid, self.q)
        axes = self._axes(grid)
        floors = (np.zeros((0, 0)), np.zeros((0, 0, 0)))
        if skip and fusion == "min" and len(grid.axes) == 3:
            key = ("floors", id(q))     # q: self.q or a cached speed sub-table
            if key not in self._axes_cache or self._axes_cache[key][0] is not q:
                self._axes_cache[key] = (q, row_floors(q, axes[3], axes[5]))
            floors = self._axes_cache[key][1]
        out = airspace_advice(xy, np.ascontiguousarray(heading, dtype=np.float64), speed,
                              float(sensing_range), float(nmac_radius), q, *axes,
                              self.grid.rho_max, self.q_terminal, FUSION_CODES[fusion], COC,
                              *floors, numba.get_num_threads() if threads is None else threads)
        return out if with_rows else out[:5]

    def _speed_slice(self, states: np.ndarray):
        """(grid over rho, theta, psi; its Q (k, 6)) when all states share speeds that sit
        on grid nodes, else None. Sub-tables are cached per speed pair."""
        if states.shape[0] == 0:
            return None
        v = states[:, 3:5]
        v0 = v[0]
        if not (v == v0).all():
            return None
        speeds = (float(v0[0]), float(v0[1]))
        if speeds in self._speed_nodes:          # the brackets of a speed pair seen before
            key = self._speed_nodes[speeds]
        else:
            nodes = []
            for axis, speed in zip(self.grid.axes[3:], speeds, strict=True):
                lower, _, frac = axis.bracket(np.array([speed]))
                nodes.append(int(lower[0]) if frac[0] == 0.0 else None)
            key = None if None in nodes else tuple(nodes)
            if len(self._speed_nodes) < 1024:   # bounded: random speeds would never repeat
                self._speed_nodes[speeds] = key
        if key is None:
            return None
        cache = self._speed_cache
        if key not in cache:
            q3 = self.q.reshape(self.grid.shape + (N_ACTIONS,))[:, :, :, key[0], key[1], :]
            q3 = np.ascontiguousarray(q3).reshape(-1, N_ACTIONS)
            cache[key] = (Grid(list(self.grid.axes[:3])), q3)
        return cache[key]

    def advisories(self, states: np.ndarray) -> np.ndarray:
        """Greedy action index (n,) at each state (ties go to the lowest index)."""
        return np.argmax(self.q_values(states), axis=1)


def solve(mdp_cfg, progress: bool = True, backend: str = "numba") -> tuple[QTable, dict]:
    """Build the transition and run value iteration for an `mdp` config.

    `backend` ("numba" or "numpy") picks the transition build and the table's lookups."""
    grid = Grid.from_config(mdp_cfg.grid)
    model = PairwiseModel.from_config(mdp_cfg, grid.rho_max)
    solver = mdp_cfg.solver   # its ranges: dac.core.config.RULES, checked before any job starts
    t0 = time.perf_counter()
    T = build_transition(grid, model, int(solver.chunk_states), progress, backend,
                         int(solver.threads))
    build_s = time.perf_counter() - t0
    R = model.reward(grid.states()).T.copy()
    Q, stats = value_iteration(T, R, model.discount, float(solver.tolerance),
                               int(solver.max_sweeps), progress, int(solver.threads), backend)
    info = {
        "states": grid.n_states, "nnz": int(T.nnz), "sweeps": stats.sweeps,
        "residual": stats.residual, "build_s": build_s, "solve_s": stats.solve_s,
        "sweep_s": stats.sweep_s,
        "transition_bytes": int(T.data.nbytes + T.indices.nbytes + T.indptr.nbytes),
    }
    return QTable(grid, model, np.ascontiguousarray(Q.T), info, backend), info


def _save(table: QTable, info: dict, path) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, q=table.q, info=json.dumps(info))


def _is_valid(path, grid: Grid) -> bool:
    try:
        with np.load(path) as data:
            q = data["q"]
            json.loads(str(data["info"]))
        return q.shape == (grid.n_states, N_ACTIONS) and bool(np.all(np.isfinite(q)))
    except Exception:
        return False


def table_path(cfg) -> Path:
    """Where the artifact cache keeps the table of `cfg.mdp`."""
    return artifact_path(cfg.paths.artifacts, "qtable", table_key(subtree(cfg, "mdp")), "npz")


def table_is_cached(cfg) -> bool:
    """Whether the table of `cfg.mdp` is in the artifact cache and valid: what
    `table_from_config` would load without solving (`dac.study` skips a done solve with it)."""
    path = table_path(cfg)
    return path.exists() and _is_valid(path, Grid.from_config(cfg.mdp.grid))


def table_from_config(cfg, progress: bool = True, q_dtype: str = "float64") -> QTable:
    """The solved table for `cfg.mdp`, from the artifact cache or solved and cached now.

    `q_dtype`: how the returned table stores Q for lookups (the artifact is float64 always)."""
    key = table_key(subtree(cfg, "mdp"))
    grid = Grid.from_config(cfg.mdp.grid)
    model = PairwiseModel.from_config(cfg.mdp, grid.rho_max)
    path = table_path(cfg)
    backend = check_backend(str(cfg.get("backend", "numba")))
    check_q_dtype(q_dtype)
    solved = {}
    damaged = path.exists()

    def build(tmp):   # under the lock, only when the table is not cached (or damaged)
        why = "its cached file is damaged" if damaged else "not cached"
        announce(f"solving the Q table mdp={cfg.mdp.name} ({grid.n_states:,} states)",
                 f"{why} under key {path.stem}", path, "solve", grid.n_states)
        with building(f"the solve of the Q table {path} (nothing half-written is kept; a "
                      "rerun solves it again)"):
            table, info = solve(cfg.mdp, progress, backend)
        solved["info"] = info
        _save(table, info, tmp)

    path, cached = get_or_build(path, build, lambda p: _is_valid(p, grid), key_cfg=key)
    with np.load(path) as data:
        q = data["q"]
        info = json.loads(str(data["info"]))
    info.update(cached=cached, path=str(path))
    return QTable(grid, model, q, info, backend, q_dtype)


def load_table(overrides: list[str] | None = None, progress: bool = True) -> QTable:
    """The table of the default config, or of the given Hydra overrides (e.g. ["mdp=small"])."""
    return table_from_config(compose(overrides), progress)
