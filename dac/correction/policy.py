"""The trained correction as an artifact, and the corrected CAS flown by the simulators.

The network is an artifact keyed by the correction config (less the keys that do not change
the result), the part of the mdp config that determines the Q table it corrects, and the
training seed: `load_or_train(cfg)` returns it from `<artifacts>/correction/<hash>.pt` or
trains it once under a file lock (parallel sweep jobs wait for one build). The training log
lands beside it as `<hash>.log.csv`, partial checkpoints as `<hash>.partial.pt`.

The corrected policy (paper "Corrected Policy"):

    pi_c(s) = argmax_a (1 - w_c) Q_lo(s, a) + w_c delta(s, a)

with Q_lo the max-min fusion of the slots' pairwise Q rows (`cas.q_lo: slots`, as the authors) or
of every sensed intruder's (`cas.q_lo: all`), and w_c the evaluation weight
(`cas.w_c`, its own knob, separate from the training weight `correction.w_c`; `cas.w_c:
training` flies the weight stored with the network, as the authors' CASIM does:
`correction_weight = policy.env.correction_weight`, CASIM/src/CAS_module.jl).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from dac.cas.encoding import (
    DEST_SCALES,
    SLOT_ENCODINGS,
    Encoder,
    destination_features,
    empty_q,
    slot_q_lo,
)
from dac.core.artifacts import announce, artifact_path, building, get_or_build
from dac.core.config import NAME_KEYS, NON_RESULT_KEYS, ConfigError, require, subtree, without
from dac.correction.network import CorrectionNet, load_network, save_network
from dac.table.mdp import COC

# correction keys left out of the network key at these values (the networks trained before the
# key existed keep their artifacts)
_KEY_DEFAULTS = {"target": "weighted"}
_DQN_KEY_DEFAULTS = {"chooser": "joint", "network": "mlp"}
# the value of cas.w_c that flies the network's stored training weight (correction.w_c)
TRAINING_WC = "training"
# the corrected CAS's network forward (cas.forward, conf/cas/_corrected.yaml): numba (the
# compiled float32 forward, dac.correction.kernels.mlp_forward; the default) | torch (the
# network module's own, the reference; what a config without the key flies)
FORWARDS = ("torch", "numba")
# why cas.forward=numba refuses a network other than the MLP
FORWARD_MLP_ONLY = ("the compiled forward (numba) is the MLP's; the attention network "
                    "(correction.dqn.network=attention) flies: torch")
# a flight `airspace_step` saw at the previous step moved one step's flight (speed x dt) to
# this relative rounding (about 1e-14 at 10 km): a new run's flight under a reused id does not
TRACK_TOLERANCE = 1e-9


def network_key(cfg) -> dict:
    """What the trained network is keyed by: correction config, Q-table config, the
    simulator's kinematics the training environment flies (sim.dt, sim.steering), seed; also
    what an interrupted training's checkpoint must match to be resumed."""
    from dac.table.vi import table_key

    corr = without(subtree(cfg, "correction"), NON_RESULT_KEYS + NAME_KEYS, "correction")
    corr = {k: v for k, v in corr.items()
            if not (k in _KEY_DEFAULTS and v == _KEY_DEFAULTS[k])}
    env = corr.get("env")
    if isinstance(env, dict) and env.get("kind") == "ring":
        # the paper's environment: keyed as before the option existed
        corr["env"] = {k: v for k, v in env.items() if k != "kind"}
    if isinstance(corr.get("dqn"), dict):
        corr["dqn"] = {k: v for k, v in corr["dqn"].items()
                       if not (k in _DQN_KEY_DEFAULTS and v == _DQN_KEY_DEFAULTS[k])}
    sim = subtree(cfg, "sim")
    kinematics = {"dt": sim["dt"], "steering": sim["steering"]}
    return {"correction": corr, "mdp": table_key(subtree(cfg, "mdp")),
            "kinematics": kinematics, "seed": int(cfg.seed)}


def network_path(cfg) -> Path:
    return artifact_path(cfg.paths.artifacts, "correction", network_key(cfg), "pt")


def log_path_of(path: Path) -> Path:
    return Path(path).with_suffix(".log.csv")


def partial_path_of(path: Path) -> Path:
    return Path(path).with_suffix(".partial.pt")


def _is_valid(path) -> bool:
    try:
        net, extra = load_network(path)
        return bool(extra.get("complete")) and all(
            torch.isfinite(p).all() for p in net.parameters())
    except Exception:
        return False


def network_is_cached(cfg) -> bool:
    """Whether the network of `cfg` is in the artifact cache and valid: what `load_or_train`
    would load without training (`dac.study` skips a done training with it)."""
    path = network_path(cfg)
    return path.exists() and _is_valid(path)


def load_or_train(cfg, table=None, progress: bool = True, allow_train: bool = True,
                  on_step=None) -> tuple[CorrectionNet, Path, bool]:
    """(network on cfg.device, artifact path, cached) for the correction of `cfg`.

    An interrupted training resumes from `<hash>.partial.pt` (its last checkpoint, written
    every correction.dqn.checkpoint_every steps); `on_step` is passed to `train`."""
    from dac.correction.dqn import train
    from dac.table.vi import table_from_config

    key = network_key(cfg)
    path = network_path(cfg)
    if not allow_train and not (path.exists() and _is_valid(path)):
        raise ConfigError(
            f"no trained correction network at {path} for correction={cfg.correction.name} "
            f"mdp={cfg.mdp.name} seed={cfg.seed}; build it with: {train_command(cfg, key)}")

    damaged = path.exists()

    def build(tmp):   # under the lock, only when the network is not cached (or damaged)
        partial = partial_path_of(path)
        why = "its cached file is damaged" if damaged else "not cached"
        steps = int(cfg.correction.dqn.total_steps)
        announce(f"training the correction network {' '.join(_named(cfg))} "
                 f"({steps:,} steps)",
                 f"{why} under key {path.stem}"
                 + (f"; resuming from its partial checkpoint {partial}" if partial.exists()
                    else ""), path, "train", steps)
        with building(lambda: interrupted_note(path, partial)):
            _build(tmp)

    def _build(tmp):
        tab = table if table is not None else table_from_config(cfg, progress=progress)
        result = train(cfg, tab, progress=progress, log_path=log_path_of(path),
                       checkpoint_path=partial_path_of(path), checkpoint_key=key,
                       on_step=on_step)
        save_network(result.net, tmp, {"complete": True, "steps": result.steps,
                                       "updates": result.updates, "wall_s": result.wall_s,
                                       "resumed_from": result.resumed_from, "key": key})

    path, cached = get_or_build(path, build, _is_valid, key_cfg=key)
    partial = partial_path_of(path)
    if partial.exists():
        partial.unlink()
    net, _ = load_network(path, str(cfg.device))
    return net, path, cached


def interrupted_note(path: Path, partial: Path) -> str:
    """What an interrupted training of the network at `path` stopped and kept."""
    if partial.exists():
        return (f"the training of the correction network {path}; its partial checkpoint "
                f"{partial} is kept: the same command resumes from it")
    return (f"the training of the correction network {path}, before its first partial "
            "checkpoint (correction.dqn.checkpoint_every): a rerun trains from the start")


def _named(cfg) -> list[str]:
    """The overrides that name a network's config: correction, its training environment
    when not the paper's ring, mdp and seed."""
    env = str(cfg.correction.get("env", {}).get("kind", "ring"))
    return ([f"correction={cfg.correction.name}"]
            + ([f"correction/env={env}"] if env != "ring" else [])
            + [f"mdp={cfg.mdp.name}", f"seed={cfg.seed}"])


def train_command(cfg, key: dict | None = None) -> str:
    """The `python -m dac.train` command line that builds the network of `cfg`: the first of
    the chosen experiment, none and each `experiment=` option whose network key is `cfg`'s."""
    from dac.core.config import compose, group_options

    key = network_key(cfg) if key is None else key
    base = _named(cfg)
    chosen = []
    try:   # the experiment the command line chose comes first
        from hydra.core.hydra_config import HydraConfig

        chosen = [HydraConfig.get().runtime.choices.get("experiment")]
    except ValueError:     # not inside a Hydra job
        pass
    for exp in dict.fromkeys([*chosen, None, *group_options("experiment")]):
        over = ([f"experiment={exp}"] if exp else []) + base
        try:
            if network_key(compose(over)) == key:
                return "python -m dac.train " + " ".join(over)
        except Exception:      # an experiment that does not compose with these choices
            continue
    return ("python -m dac.train " + " ".join(base)
            + " plus the overrides of correction.*, mdp.*, sim.dt and sim.steering you flew")


def all_q_lo(table, pair_states, owner, n_own: int, sensing_range: float) -> np.ndarray:
    """Q_lo (n_own, 6): min over every sensed intruder (rho <= sensing_range) of its
    pairwise Q row (VICASMulti's fusion); the table's terminal values where none is sensed."""
    s = np.asarray(pair_states, dtype=float).reshape(-1, 5)
    own = np.asarray(owner, dtype=np.int64).reshape(-1)
    keep = s[:, 0] <= sensing_range
    s, own = s[keep], own[keep]
    q_lo = np.tile(empty_q(table), (n_own, 1))
    if s.shape[0]:
        order = np.argsort(own, kind="stable")
        own = own[order]
        q = table.q_values(s[order])
        first = np.flatnonzero(np.r_[True, own[1:] != own[:-1]])
        q_lo[own[first]] = np.minimum.reduceat(q, first, axis=0)
    return q_lo


class CorrectedCAS:
    """VICASMulti plus the deep correction; `advise(obs)` follows the `dac.cas.base` interface.

    dest_scale "fixed": the destination inputs are divided by the encoder's scale (10 km);
    "route": by each flight's nominal route length `obs.route_len` (m), as CASIM does.

    backend "numpy": the reference (`corrected_values`: the numpy encoding, the table's
    lookups, the network). "numba": the compiled kernels of `dac.correction.kernels` for the
    slots, the input and Q_lo (the same values bit for bit, up to which of two intruders at
    exactly the same range fills a slot), and in the airspace its whole step without pair
    arrays (`airspace_step`). forward "torch": the network's own forward; "numba": the
    compiled float32 forward (`kernels.mlp_forward`: torch's values to about 1e-7 relative,
    not bit for bit, so an advisory can differ where two corrected values are that close).
    """

    Q_LO = ("slots", "all")

    def __init__(self, name: str, table, encoder: Encoder, net: CorrectionNet, w_c: float,
                 device: str = "cpu", coc_when_clear: bool = True, q_lo: str = "slots",
                 dest_scale: str = "fixed", backend: str = "numpy", forward: str = "torch",
                 dt: float | None = None):
        require(q_lo in self.Q_LO, "cas.q_lo", f"must be one of {', '.join(self.Q_LO)}", q_lo)
        require(backend in ("numba", "numpy"), "backend", "must be numba or numpy", backend)
        require(forward in FORWARDS, "cas.forward", f"must be one of {', '.join(FORWARDS)}",
                forward)
        arch = getattr(net, "arch", None) or {}
        require(arch.get("obs_dim", encoder.obs_dim) == encoder.obs_dim, "correction.encoding",
                f"the network takes {arch.get('obs_dim')} inputs, the {encoder.scheme} encoding "
                f"gives {encoder.obs_dim} (a network trained with another encoding)",
                encoder.scheme)
        mlp = arch.get("network", "mlp") == "mlp"
        require(forward == "torch" or mlp, "cas.forward", FORWARD_MLP_ONLY, forward)
        # numba (the compiled kernels, dac.correction.kernels) needs a solved QTable on the
        # numba backend and a 4-slot encoding (sector, closest); anything else (a test's
        # stand-in table, the attention encoding) flies the numpy reference: the numpy
        # encoding over the table's lookups, the simulator's sensed pairs and `advise`
        self.backend = backend if getattr(table, "backend", None) == "numba" and hasattr(
            table, "grid") and encoder.scheme in SLOT_ENCODINGS else "numpy"
        self.forward = forward
        # the airspace step's length (s): `airspace_step` tells a flight it saw at the
        # previous step (moved one step's flight) from a new one; None: no airspace_step
        self.dt = None if dt is None else float(dt)
        self._weights = net.export_arrays() if forward == "numba" else None
        self._table_cache: dict = {}   # one speed (m/s) or None -> `_table_args`
        self._scale = np.array([encoder.rho_scale, encoder.angle_scale, encoder.angle_scale,
                                encoder.speed_scale, encoder.speed_scale])
        self.reset()
        require(dest_scale in DEST_SCALES, "sim.casim.dest_scale",
                f"must be one of {', '.join(DEST_SCALES)}", dest_scale)
        self.dest_scale = dest_scale
        self.q_lo = q_lo
        self.name = name
        self.table = table
        self.encoder = encoder
        self.net = net
        self.w_c = float(w_c)
        self.device = torch.device(device)
        self.coc_when_clear = coc_when_clear
        # the airspace's StageTimer (dac.sim.airspace), to mark this CAS's own stages within
        # the step's "decide" (benchmarks/speed/profile_corrected.py); None: off
        self.timer = None

    def _mark(self, stage: str) -> None:
        if self.timer is not None:
            self.timer.mark(stage)

    def corrected_values(self, pair_states, owner, n_own, dest_features, route_len=None
                         ) -> tuple[np.ndarray, np.ndarray]:
        """(q (n_own, 6) corrected values, sensed (n_own,) whether any slot is filled).

        route_len (n_own,) m: each flight's nominal route length (used under dest_scale
        "route")."""
        scale = self._dest_scale(n_own, route_len) if self.dest_scale == "route" else None
        x, slots, present = self.encoder.encode(pair_states, owner, n_own, dest_features,
                                                scale)
        self._mark("encoding (slots + scaling)")
        if self.q_lo == "slots":
            q_lo = slot_q_lo(self.table, slots, present)
        else:
            q_lo = all_q_lo(self.table, pair_states, owner, n_own, self.encoder.sensing_range)
        self._mark("Q_lo")
        return self._corrected(x, q_lo, n_own), present.any(axis=1)

    def _corrected(self, x, q_lo, n_own) -> np.ndarray:
        """(1 - w_c) Q_lo + w_c delta(x), or Q_lo alone at w_c = 0."""
        if not (self.w_c > 0.0 and n_own):
            return q_lo
        if self.forward == "numba":
            from dac.correction.kernels import mlp_forward

            delta = mlp_forward(x, *self._weights).astype(np.float64)
            self._mark("network forward (numba)")
        else:
            # inference mode: the same kernels as no_grad, less bookkeeping per op
            with torch.inference_mode():
                delta = self.net(torch.as_tensor(x, device=self.device)).double().cpu().numpy()
            self._mark("network forward (torch)")
        return (1.0 - self.w_c) * q_lo + self.w_c * delta

    def _advisories(self, q, sensed) -> np.ndarray:
        adv = np.argmax(q, axis=1).astype(np.int64)
        if self.coc_when_clear:
            adv[~sensed] = COC
        self._mark("corrected sum + argmax")
        return adv

    def _dest_scale(self, n, route_len) -> np.ndarray:
        """(n,) what the destination distances are divided by (`Encoder.encode`)."""
        if self.dest_scale == "route":
            if route_len is None:
                raise ConfigError("sim.casim.dest_scale=route needs each flight's nominal route "
                                  "length, which only the airspace simulator has; valid "
                                  f"here: fixed (choices: {', '.join(DEST_SCALES)})")
            return np.ascontiguousarray(route_len, dtype=np.float64)
        return np.full(n, self.encoder.dest_scale)

    def _table_args(self, states) -> tuple:
        """The table arrays the kernels interpolate at `states` (m, 5): the (rho, theta,
        psi) sub-table of their speeds' nodes where every pair flies the same node speeds
        (as `QTable.q_values` takes it; the same rows bit for bit either way), else the
        whole table."""
        table = self.table
        v = np.asarray(states, dtype=np.float64).reshape(-1, 5)[:, 3:5]
        one = bool(v.shape[0]) and bool((v == v[0]).all())
        key = (float(v[0, 0]), float(v[0, 1])) if one else None
        if key not in self._table_cache:
            probe = np.zeros((1 if one else 0, 5))
            probe[:, 3:] = v[:1]
            sub = table._speed_slice(probe)
            grid, q = sub if sub is not None else (table.grid, table.q)
            if len(self._table_cache) >= 64:   # bounded: random speeds would never repeat
                self._table_cache.clear()
            self._table_cache[key] = (q, *table._axes(grid), float(table.grid.rho_max),
                                      np.asarray(table.q_terminal, dtype=np.float64))
        return self._table_cache[key]

    def _delta(self, x, n_own) -> np.ndarray:
        """The network's correction (n, 6) float32 at x, or (0, 6) where unused (w_c = 0)."""
        if not (self.w_c > 0.0 and n_own):
            return np.empty((0, 6), dtype=np.float32)
        if self.forward == "numba":
            from dac.correction.kernels import mlp_forward

            delta = mlp_forward(x, *self._weights)
            self._mark("network forward (numba)")
            return delta
        with torch.inference_mode():
            delta = self.net(torch.as_tensor(x, device=self.device)).cpu().numpy()
        self._mark("network forward (torch)")
        return np.ascontiguousarray(delta, dtype=np.float32)

    def compiled_advice(self, states, starts, dest_features, route_len=None) -> np.ndarray:
        """What `advise` gives on the numpy reference, from the compiled kernels: the pairs
        of ownship i are rows starts[i]:starts[i + 1] of `states` (m, 5)."""
        from dac.correction.kernels import corrected_advice, encode_q_lo

        enc = self.encoder
        require(enc.scheme in SLOT_ENCODINGS, "correction.encoding",
                f"the compiled step encodes only {', '.join(SLOT_ENCODINGS)} (backend=numpy "
                "flies the others)", enc.scheme)
        n = starts.shape[0] - 1
        states = np.ascontiguousarray(states, dtype=np.float64).reshape(-1, 5)
        x, q_lo, sensed = encode_q_lo(
            states, np.ascontiguousarray(starts, dtype=np.int64),
            np.ascontiguousarray(dest_features, dtype=np.float64).reshape(n, 3),
            self._dest_scale(n, route_len), float(enc.sensing_range), enc.scheme == "closest",
            self.q_lo == "all", self._scale, *self._table_args(states))
        self._mark("encoding + Q_lo (numba)")
        adv = corrected_advice(q_lo, self._delta(x, n), self.w_c, sensed,
                               bool(self.coc_when_clear), COC)
        self._mark("corrected sum + argmax")
        return adv

    def advise(self, obs) -> np.ndarray:
        self._mark("decide")   # the boundary of this CAS's own stages
        dest = destination_features(obs.xy, obs.heading, obs.dest, obs.prev_dist)
        self._mark("destination features")
        route_len = getattr(obs, "route_len", None)
        if self.backend == "numba":
            states, own = obs.states, np.asarray(obs.own, dtype=np.int64).reshape(-1)
            if own.size > 1 and not (own[1:] >= own[:-1]).all():   # rows not by ownship
                order = np.argsort(own, kind="stable")
                states, own = np.asarray(states).reshape(-1, 5)[order], own[order]
            return self.compiled_advice(states, np.searchsorted(own, np.arange(obs.n + 1)),
                                        dest, route_len)
        q, sensed = self.corrected_values(obs.states, obs.own, obs.n, dest, route_len)
        return self._advisories(q, sensed)

    # -- the airspace's whole step ---------------------------------------------------------
    def reset(self) -> None:
        """Forget the flights seen (`airspace_step`'s memory)."""
        self._seen_ids = np.empty(0, dtype=np.int64)
        self._seen = np.empty((0, 5))    # x, y, distance to destination, route length, step

    def airspace_step(self, xy, heading, speed, sensing_range: float, nmac_radius: float,
                      ids=None, dest=None):
        """`dac.cas.base.OneStep` (counts, close pairs, advisory, nearest intruder) of a whole
        airspace step in the compiled kernels (`dac.correction.kernels`, no k-d tree, no
        sort): the advisories `advise` gives the airspace's observations, with the previous
        distances and route lengths tracked by id (`kernels.track_destinations`). None on the
        numpy backend, or without `dt` (then the simulator senses, observes and calls
        `advise`)."""
        if self.backend != "numba" or self.dt is None or ids is None or dest is None:
            return None
        from dac.cas.base import OneStep
        from dac.correction.kernels import pair_rows, sensed_pairs, track_destinations

        xy = np.ascontiguousarray(xy, dtype=np.float64)
        heading = np.ascontiguousarray(heading, dtype=np.float64)
        speed = np.ascontiguousarray(speed, dtype=np.float64)
        dest = np.asarray(dest, dtype=np.float64)
        ids = np.asarray(ids, dtype=np.int64)
        self._mark("decide")
        starts, intr, dx, dy, close, nearest = sensed_pairs(xy, float(sensing_range),
                                                            float(nmac_radius))
        self._mark("sensing (numba)")
        # numpy's arctan2, as `traffic.observe` takes it (its SIMD loop is not libm's)
        states = pair_rows(starts, intr, dx, dy, np.arctan2(dy, dx), heading, speed)
        self._mark("pair states (numba)")
        # the destination features with the previous distances and route lengths tracked by
        # id: a flight seen at the previous step that moved one step's flight since has the
        # distance seen then and the route length seen first; any other has just taken off
        # (it is at its origin, as the airspace's previous distance and route length say)
        if ids.size > 1 and not (ids[1:] > ids[:-1]).all():
            raise ValueError("airspace_step: ids must be ascending (the airspace's order)")
        d = dest - xy
        dest_f, route, self._seen = track_destinations(
            ids, xy, heading, dest, np.arctan2(d[:, 1], d[:, 0]), speed * self.dt,
            self._seen_ids, self._seen, TRACK_TOLERANCE)
        self._seen_ids = ids.copy()
        self._mark("destination features")
        adv = self.compiled_advice(states, starts, dest_f, route)
        return OneStep(np.diff(starts), close, adv, nearest)


def flown_train_cfg(cfg):
    """The config the flown network was trained with: `cfg` with the seed of `cas.train_seed`
    (the top-level seed is the traffic's)."""
    train_cfg = copy.deepcopy(cfg)
    OmegaConf.set_struct(train_cfg, False)
    train_cfg.seed = int(cfg.cas.get("train_seed", cfg.seed))
    return train_cfg


def flown_network_key(cfg) -> dict:
    """The artifact key of the network a corrected CAS of `cfg` flies (nothing is built)."""
    return network_key(flown_train_cfg(cfg))


def stored_training_weight(path) -> float:
    """The training weight correction.w_c recorded with the network artifact at `path`."""
    _, extra = load_network(path)
    try:
        return float(extra["key"]["correction"]["w_c"])
    except (KeyError, TypeError):
        raise ConfigError(f"cas.w_c={TRAINING_WC}: the network at {path} records no training "
                          "weight (key.correction.w_c); give cas.w_c as a number in [0, 1]"
                          ) from None


def flown_w_c(cfg, path=None) -> float:
    """The evaluation weight a corrected CAS of `cfg` flies: cas.w_c, or with `cas.w_c:
    training` the weight stored with its network (at `path`, else its artifact path)."""
    w_c = cfg.cas.w_c
    if isinstance(w_c, str):
        require(w_c == TRAINING_WC, "cas.w_c", f"must be a number in [0, 1] or {TRAINING_WC!r}",
                w_c)
        return stored_training_weight(path if path is not None
                                      else network_path(flown_train_cfg(cfg)))
    return float(w_c)


def corrected_cas(cfg) -> CorrectedCAS:
    """Factory for `cas=corrected_sector` / `corrected_closest` / `corrected_attention` (the
    dac.cas.base registry)."""
    from dac.table.vi import check_backend, table_from_config

    cas = cfg.cas
    if str(cas.encoding) != str(cfg.correction.encoding):
        raise ConfigError(
            f"cas={cas.name} flies the {cas.encoding} encoding but correction="
            f"{cfg.correction.name} uses {cfg.correction.encoding}; drop the correction= "
            f"override (cas={cas.name} selects correction={cas.encoding})")
    # before the network is trained: the compiled forward is the MLP's
    forward = str(cas.get("forward", "torch"))
    require(forward == "torch" or str(cfg.correction.dqn.get("network", "mlp")) == "mlp",
            "cas.forward", FORWARD_MLP_ONLY, forward)
    # a forward pass of this small net is per-op overhead: extra intra-op threads only
    # contend (measured: docs/reproduce/benchmarks.md, "Timings moved out of the code")
    torch.set_num_threads(int(cas.get("threads", 1)))
    train_cfg = flown_train_cfg(cfg)
    table = table_from_config(cfg, progress=False)
    # a progress bar only where stderr is a terminal (tqdm decides): never in a piped log
    net, path, _ = load_or_train(train_cfg, table, progress=bool(cfg.get("sim", {}).get(
        "progress", True)), allow_train=bool(cas.get("train_if_missing", True)))
    dest_scale = str(cfg.get("sim", {}).get("casim", {}).get("dest_scale", "fixed"))
    sim = cfg.get("sim", {})
    return CorrectedCAS(str(cas.name), table, Encoder.from_config(cfg.correction), net,
                        flown_w_c(cfg, path), str(cfg.device),
                        bool(cas.get("coc_when_clear", True)), str(cas.get("q_lo", "slots")),
                        dest_scale, check_backend(str(cfg.get("backend", "numba"))),
                        str(cas.get("forward", "torch")),
                        float(sim["dt"]) if "dt" in sim else None)
