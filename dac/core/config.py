"""The ground layer of the config: its errors, composition and the rule table.

`compose(overrides)` gives the same config as the command line does, for notebooks and
tests; `RULES` / `check_values(cfg)` state the type and range of every numeric key once;
`cells(overrides)` / `compose_many(jobs)` enumerate and compose a sweep's cells;
`project_path` and `paths()` resolve the study's folders against the project root. This
module imports no dac module: the cross-module checks are `dac.cli.checks` (`validate(cfg)`,
`check_overrides(overrides)`), called by `dac.cli.entry`.
"""

from __future__ import annotations

import copy
import fnmatch
import itertools
import math
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"   # dac/core/config.py -> the checkout


class ConfigError(ValueError):
    """A config value the study cannot run with; the message names the key."""


def memoize_config_files() -> None:
    """Parse each config file's YAML once per process (Hydra parses every file again for every
    composition, in pure-Python YAML: most of a composition's time when a study or a sweep
    checks hundreds of cells). Keyed by the file's real path, size and mtime, so an edited
    file is read again; each load still gets its own fresh config object. Idempotent. It
    replaces `load_config` of hydra-core 1.3's `FileConfigSource` (the version pinned in
    pyproject.toml); tests/test_config_memo.py checks its compositions against Hydra's own."""
    from hydra._internal.core_plugins.file_config_source import FileConfigSource
    from hydra.plugins.config_source import ConfigLoadError, ConfigResult, ConfigSource

    if getattr(FileConfigSource.load_config, "memoized", False):
        return
    import yaml
    from omegaconf._utils import get_yaml_loader

    parsed: dict[tuple, tuple] = {}

    def load_config(self, config_path: str) -> ConfigResult:
        full_path = os.path.realpath(os.path.join(self.path,
                                                  self._normalize_file_name(config_path)))
        try:
            st = os.stat(full_path)
        except FileNotFoundError:
            raise ConfigLoadError(f"Config not found : {full_path}") from None
        key = (full_path, st.st_size, st.st_mtime_ns)
        if key not in parsed:
            with open(full_path, encoding="utf-8") as f:
                text = f.read()
            parsed[key] = (ConfigSource._get_header_dict(text[:512]),
                           yaml.load(text, Loader=get_yaml_loader()))
        header, obj = parsed[key]
        cfg = OmegaConf.create() if obj is None else OmegaConf.create(copy.deepcopy(obj))
        return ConfigResult(config=cfg, path=f"{self.scheme()}://{self.path}",
                            provider=self.provider, header=dict(header))

    load_config.memoized = True
    load_config.__wrapped_original__ = FileConfigSource.load_config
    FileConfigSource.load_config = load_config
    canonical_numbers_in_overrides()


# ---------------------------------------------------------------- equal numbers -----------
# `mdp.reward.w_conflict=50` and `=50.0` are one setting: every value override is rewritten
# to one spelling of its number before it is applied (`canonical_number`), so the job's
# config, its table / network / result keys, its multirun folder name and its `overrides`
# column are the same whichever was typed. The spelling: the type of the value it replaces
# (a float key's `50` is `50.0`, as the conf files and `dac.frontier` write it, so every
# default and every artifact the study made keeps its key; an integer key's `3.0` is `3`);
# for a key with no number to replace, a float equal to an integer becomes that integer;
# booleans stay booleans.


def canonical_number(value, current=None):
    """`value` (an override's parsed value: a number, list, dict, ...) in its one spelling
    against the `current` value it replaces (None: none), recursively in lists and dicts:
    a number takes the type of the number it replaces (an integer key keeps a non-integer
    float, which validation then refuses)."""
    if isinstance(value, dict):
        cur = current if isinstance(current, dict) else {}
        return {k: canonical_number(v, cur.get(k)) for k, v in value.items()}
    if isinstance(value, list):
        cur = current if isinstance(current, list) and len(current) == len(value) else None
        return [canonical_number(v, cur[i] if cur else None) for i, v in enumerate(value)]
    if not _is_number(value):
        return value
    if isinstance(current, float):
        return float(value)
    if (isinstance(current, int) and not isinstance(current, bool) or current is None) \
            and isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _override_text(value) -> str | None:
    """The override grammar's text of a canonical value (None: one this does not write)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        items = [_override_text(v) for v in value]
        return None if None in items else "[" + ",".join(items) + "]"
    if isinstance(value, dict):
        items = [_override_text(v) for v in value.values()]
        if None in items or not all(isinstance(k, str) and k.isidentifier() for k in value):
            return None
        return "{" + ",".join(f"{k}:{t}" for k, t in zip(value, items, strict=True)) + "}"
    return None


def canonical_override(override, cfg) -> None:
    """Rewrite the parsed Hydra `override` in place (its value and its `input_line`, which
    Hydra records in `hydra.overrides.task` and the folder name) to `canonical_number`
    against its key's value in `cfg`; a group choice, a deletion or a sweep is left as is."""
    import json

    if override.package is not None or override.is_delete() or override.is_sweep_override():
        return
    value = override.value()
    if not isinstance(value, int | float | list | dict):
        return
    try:
        current = OmegaConf.select(cfg, override.key_or_group, default=None,
                                   throw_on_missing=False)
        if OmegaConf.is_config(current):
            current = OmegaConf.to_container(current, resolve=True)
    except Exception:  # noqa: BLE001 - an unresolvable value: compared with nothing
        current = None
    new = canonical_number(value, current)
    if json.dumps(new, default=str) == json.dumps(value, default=str):
        return
    text = _override_text(new)
    if text is None:
        return
    prefix = "++" if override.is_force_add() else "+" if override.is_add() else ""
    override._value = new
    override.input_line = f"{prefix}{override.key_or_group}={text}"


def canonical_numbers_in_overrides() -> None:
    """Make Hydra apply every value override in its canonical spelling (`canonical_override`,
    against the config it is applied to): each composition (a job's, `compose`, the
    sweeper's launch-side check) then gives one config for `=50` and `=50.0`. Idempotent;
    installed with `memoize_config_files` (hydra-core 1.3's `_apply_overrides_to_config`)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    original = ConfigLoaderImpl._apply_overrides_to_config
    if getattr(original, "canonical", False):
        return

    def apply(overrides, cfg) -> None:
        for o in overrides:
            canonical_override(o, cfg)
            original([o], cfg)

    apply.canonical = True
    apply.__wrapped_original__ = original
    ConfigLoaderImpl._apply_overrides_to_config = staticmethod(apply)


def compose(overrides: list[str] | None = None) -> DictConfig:
    """Compose the root config with Hydra overrides, outside of a Hydra app."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    memoize_config_files()
    overrides = list(overrides or [])
    check_group_choices(overrides)  # (values are validated by `validate`, not here)
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=overrides)


# Config folders searched after conf/ (os.pathsep-separated; hydra_plugins/dac_searchpath
# adds them to Hydra's search path): a new option of a group, such as conf/cas/<name>.yaml,
# can live outside the checkout (docs/extend/add-a-cas.md)
CONFIG_PATH_ENV = "DAC_CONFIG_PATH"


def config_dirs() -> list[Path]:
    """conf/, then the folders named by $DAC_CONFIG_PATH, in Hydra's search order."""
    extra = os.environ.get(CONFIG_PATH_ENV, "").split(os.pathsep)
    return [CONF_DIR, *(Path(p).resolve() for p in extra if p)]


def group_options(group: str) -> list[str]:
    """The option names of a config group (the yaml files in <dir>/<group>/ of `config_dirs`)."""
    return sorted({p.stem for d in config_dirs() for p in (d / group).glob("*.yaml")
                   if not p.stem.startswith("_")})


def in_all_options(group: str) -> list[str]:
    """What `<group>=all` flies: the options of `group_options` less those whose file sets
    `<group>.in_all: false` (variants beyond the paper whose network is not yet trained at
    full size, named explicitly to fly them; not a result key)."""
    out = []
    for name in group_options(group):
        path = next(d / group / f"{name}.yaml" for d in config_dirs()
                    if (d / group / f"{name}.yaml").exists())
        node = (yaml.safe_load(path.read_text()) or {}).get(group, {})
        if not (isinstance(node, dict) and node.get("in_all") is False):
            out.append(name)
    return out


def check_group_choices(overrides: list[str]) -> None:
    """Fail early, listing the valid options, on an unknown `group=option` override."""
    for item in overrides:
        if "=" not in item or item.startswith(("+", "~", "hydra")):
            continue
        key, value = item.split("=", 1)
        if "." in key or not (CONF_DIR / key).is_dir():
            continue
        if value.startswith(("glob(", "choice(", "range(")) or value in ("null", "all"):
            continue
        choices = [v.strip() for v in value.split(",")]
        valid = group_options(key)
        unknown = [c for c in choices if c not in valid]
        if unknown:
            raise ConfigError(
                f"unknown {key} option {', '.join(repr(u) for u in unknown)}; "
                f"valid {key} options: {', '.join(valid)}"
            )


def require(cond: bool, key: str, message: str, value) -> None:
    """Raise a ConfigError naming `key` unless `cond` holds."""
    if not cond:
        raise ConfigError(f"{key}={value!r}: {message}")


def subtree(cfg: DictConfig, key: str) -> dict:
    """A resolved plain-dict copy of one config subtree (what an artifact is keyed by)."""
    return OmegaConf.to_container(cfg[key], resolve=True)


# ---------------------------------------------------------------- result keys -------------
# The config keys that change no result, stated once: where files go, Hydra and its launcher,
# the study's bookkeeping (its stage lists, seeds and rates to sweep: each cell has its own
# seed and rate), progress bars, thread counts and logging cadence, the CAS factory's import
# path (`cas._target_`: `cas.name` already names the CAS). The result key
# (`dac.analysis.results.result_config`), the table key (`dac.table.vi.table_key`), the network
# key and the training checkpoint's key (`dac.correction.policy.network_key`) all drop them;
# conf/config.yaml's
# `override_dirname.exclude_keys` is checked against them (tests/test_results.py).
NON_RESULT_KEYS = ("hydra", "paths", "sweep_id", "force", "study", "device", "sim.progress",
                   "cas.in_all",
                   "sim.threads", "mdp.solver.threads", "mdp.solver.chunk_states",
                   "correction.dqn.threads",
                   "correction.dqn.log_every", "correction.dqn.checkpoint_every",
                   "cas.threads", "cas.train_if_missing", "sim.timeseries",
                   "cas._target_")
# names that label a subtree: the artifact built from it (table, network) does not depend
# on them (a result still records them)
NAME_KEYS = ("mdp.name", "correction.name")


def is_non_result(key: str) -> bool:
    """Whether the dotted `key` (or a Hydra group such as `hydra/launcher`) is, or lies
    under, one of `NON_RESULT_KEYS`."""
    return any(key == k or key.startswith((k + ".", k + "/")) for k in NON_RESULT_KEYS)


def without(tree: dict, keys, prefix: str = "") -> dict:
    """A copy of the plain dict `tree` less the dotted `keys`; with `prefix` (e.g. "mdp"),
    `tree` is that subtree and only the keys under it apply."""
    out = copy.deepcopy(tree)
    head = prefix + "." if prefix else ""
    for key in keys:
        if not key.startswith(head):
            continue
        *parents, leaf = key[len(head):].split(".")
        node = out
        for p in parents:
            node = node.get(p) if isinstance(node, dict) else None
        if isinstance(node, dict):
            node.pop(leaf, None)
    return out


# ---------------------------------------------------------------- paths -------------------

PROJECT_ROOT = CONF_DIR.parent


def project_path(path) -> str:
    """`path` made absolute: as given if absolute, else under the project root (never the
    current folder), normalised (so `p3/` and `p3` are the same folder)."""
    p = Path(str(path)).expanduser()
    if not p.is_absolute():
        p = PROJECT_ROOT / p
    return os.path.normpath(str(p))


def _register_resolvers() -> None:
    if not OmegaConf.has_resolver("dac.path"):
        OmegaConf.register_new_resolver("dac.path", project_path)
    if not OmegaConf.has_resolver("dac.unique"):
        # one token per process: a single run's folder suffix, so two runs started in the
        # same second (or the same microsecond on two machines) never share a folder
        token = f"{os.getpid()}-{secrets.token_hex(3)}"
        OmegaConf.register_new_resolver("dac.unique", lambda: token)


_register_resolvers()


def paths(overrides: list[str] | None = None) -> dict[str, Path]:
    """The study's folders (`paths.*` of the composed config: outputs, artifacts, multirun,
    figures), absolute, honouring DAC_OUTPUTS."""
    cfg = compose(overrides)
    return {k: Path(v) for k, v in OmegaConf.to_container(cfg.paths, resolve=True).items()}


# ---------------------------------------------------------------- validation --------------
# Table-driven: key (fnmatch pattern over dotted keys) -> Rule. A key matching several
# patterns takes the first. Every number of the composed config must be finite and of the
# type of its default (so `sim.duration_s=abc` or an empty value fails for any numeric key,
# listed here or not); the keys listed here must also lie in their range. Other sessions add
# their keys with `add_rules({...})`; cross-key checks live in each module's `validate(cfg)`
# and are collected by `dac.cli.checks.VALIDATORS`.


@dataclass(frozen=True)
class Rule:
    """Allowed values of a numeric key: kind ("int" or "float") and bounds (None: open)."""

    kind: str = "float"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def describe(self) -> str:
        what = "an integer" if self.kind == "int" else "a finite number"
        def num(x):
            return f"{int(x)}" if self.kind == "int" else f"{x:g}"

        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {num(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {num(self.hi)}")
        return what + (" " + " and ".join(parts) if parts else "")

    def ok(self, x) -> bool:
        if self.kind == "int" and (isinstance(x, bool) or not isinstance(x, int)):
            return False
        if self.lo is not None and not (x > self.lo if self.lo_open else x >= self.lo):
            return False
        return self.hi is None or (x < self.hi if self.hi_open else x <= self.hi)


POS = Rule("float", 0.0, lo_open=True)
NONNEG = Rule("float", 0.0)
POS_INT = Rule("int", 1)
NONNEG_INT = Rule("int", 0)
UNIT_OPEN = Rule("float", 0.0, 1.0, lo_open=True, hi_open=True)
UNIT = Rule("float", 0.0, 1.0)

RULES: dict[str, Rule] = {
    "seed": Rule("int", 0, 2**32 - 1),
    "rate": POS,
    "study.jobs": POS_INT,
    "study.train_seeds": POS_INT,
    # the pairwise MDP and its solver
    "mdp.dt": POS,
    "mdp.grid.*.n": POS_INT,
    "mdp.noise.w_*": UNIT,
    "mdp.noise.*": NONNEG,
    "mdp.reward.rho_nmac": POS,
    "mdp.reward.*": NONNEG,
    "mdp.solver.discount": UNIT_OPEN,
    "mdp.solver.tolerance": POS,
    "mdp.solver.max_sweeps": POS_INT,
    "mdp.solver.chunk_states": POS_INT,
    "mdp.solver.threads": POS_INT,
    # simulators
    "sim.dt": POS,
    "sim.speed": POS,
    "sim.duration_s": POS,
    "sim.square_m": POS,
    "sim.n_initial": NONNEG_INT,
    "sim.max_airborne": POS_INT,
    "sim.*radius*": POS,
    "sim.sensing_range": POS,
    "sim.min_separation": NONNEG,
    "sim.episodes": POS_INT,
    "sim.batch_episodes": POS_INT,
    "sim.n_angles": POS_INT,
    "sim.max_steps": POS_INT,
    "sim.samples": POS_INT,
    "sim.cells": Rule("int", 2),
    "sim.extent": POS,
    "sim.dest_distance": POS,
    "sim.rho_min": NONNEG,
    "sim.steering.snap_deg": NONNEG,
    "sim.steering.*": POS,
    # the corrected CAS and its training
    "cas.w_c": UNIT,
    "cas.train_seed": Rule("int", 0, 2**32 - 1),
    "cas.threads": POS_INT,
    # the MVP baseline (conf/cas/mvp.yaml)
    "cas.nmac_radius_m": POS,
    "cas.pz_margin": POS,
    "cas.lookahead_s": POS,
    "cas.resolution_factor": Rule("float", 1.0),
    "cas.headon_dcpa_m": POS,
    "cas.tcpa_floor_s": POS,
    "cas.bounce_deg": Rule("float", 0.0, 180.0),
    "cas.continuity": Rule("float", 1.0),
    "correction.w_c": UNIT,
    "correction.sensing_range": POS,
    "correction.scale.*": POS,
    "correction.dqn.discount": UNIT_OPEN,
    "correction.dqn.lr": POS,
    "correction.dqn.eps_*": UNIT,
    "correction.dqn.per_*": NONNEG,
    "correction.dqn.hidden.*": POS_INT,
    "correction.max_intruders": POS_INT,
    "correction.dqn.embed": POS_INT,
    "correction.dqn.heads": POS_INT,
    "correction.dqn.learning_starts": NONNEG_INT,
    "correction.dqn.total_steps": POS_INT,
    "correction.dqn.batch_size": POS_INT,
    "correction.dqn.train_freq": POS_INT,
    "correction.dqn.target_update": POS_INT,
    "correction.dqn.buffer_size": POS_INT,
    "correction.dqn.log_every": POS_INT,
    "correction.dqn.checkpoint_every": NONNEG_INT,
    "correction.dqn.threads": POS_INT,
    "correction.dqn.*": Rule("float", 0.0, lo_open=True),
    "correction.env.n_envs": POS_INT,
    "correction.env.max_steps": POS_INT,
    "correction.env.n_intruders.*": POS_INT,
    "correction.env.*radius*": POS,
    "correction.env.*speed*": POS,
    "correction.env.softmax_temperature": POS,
    "correction.reward.rho_nmac": POS,
    "correction.reward.*": NONNEG,
}

# keys that hold numbers but are not checked (none yet: a place for exceptions)
UNCHECKED: set[str] = set()
# (key, word): a word a numeric key may hold instead of a number (cas.w_c=training: the
# network's stored training weight, dac.correction.policy.flown_w_c)
NUMBER_WORDS: set[tuple[str, str]] = {("cas.w_c", "training")}


def add_rules(rules: dict[str, Rule], first: bool = True) -> None:
    """Register rules for new keys (placed before the existing ones when `first`)."""
    global RULES
    RULES = {**rules, **RULES} if first else {**RULES, **rules}


def rule_for(key: str, default=None) -> Rule | None:
    """The rule of `key`: an exact entry always; a wildcard entry only where the default
    value is a number (so `correction.dqn.*` does not claim `dueling: true`)."""
    if key in RULES:
        return RULES[key]
    for pattern, rule in RULES.items():
        if fnmatch.fnmatchcase(key, pattern) and _is_number(default):
            return rule
    return None


def _leaves(node, prefix: str = ""):
    """(dotted key, value) of every scalar leaf of a nested dict/list."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        if isinstance(v, dict | list):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _flat(cfg) -> dict:
    data = cfg if isinstance(cfg, dict) else OmegaConf.to_container(cfg, resolve=True)
    data = {k: v for k, v in data.items() if k != "hydra"}
    return dict(_leaves(data))


def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def check_values(cfg, reference=None) -> None:
    """Type and range of every number in `cfg`: a non-number where the default (`reference`,
    the config with the same group choices but no value overrides) holds a number, an
    empty value, a non-finite number, or a value outside its `RULES` range."""
    flat = _flat(cfg)
    ref = _flat(reference) if reference is not None else {}
    for key, value in flat.items():
        if key in UNCHECKED or (key, value) in NUMBER_WORDS:
            continue
        rule = rule_for(key, ref.get(key))
        expects_number = rule is not None or _is_number(ref.get(key))
        if not expects_number:
            continue
        allowed = (rule or Rule("int" if isinstance(ref.get(key), int) else "float")).describe()
        allowed += "".join(f" or {w!r}" for k, w in sorted(NUMBER_WORDS) if k == key)
        if value is None or value == "":
            if ref.get(key) is None and key in ref:
                continue  # an optional key, null by default
            raise ConfigError(f"{key}={value!r}: empty value; expected {allowed}")
        if not _is_number(value):
            if isinstance(value, list | dict) or rule is None and key not in ref:
                continue
            raise ConfigError(f"{key}={value!r}: not a number; expected {allowed}")
        if not math.isfinite(value):
            raise ConfigError(f"{key}={value!r}: not finite; expected {allowed}")
        if rule is not None and rule.kind == "int" and isinstance(value, float) \
                and not value.is_integer():
            raise ConfigError(f"{key}={value!r}: not an integer; expected {allowed}")
        if rule is not None:
            if rule.kind == "int" and isinstance(value, float) and value.is_integer() \
                    and isinstance(ref.get(key), float):
                pass
            elif not rule.ok(value):
                raise ConfigError(f"{key}={value!r}: out of range; expected {allowed}")


def check_tree(node, prefix: str) -> None:
    """The rule table's ranges on one config subtree (`node`, found at the dotted `prefix`
    of the root config): what a library entry point (`vi.solve`, a `from_config`) runs, so a
    caller that skipped `dac.cli.checks` still gets the one-line error naming the key."""
    data = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
    for part in reversed(prefix.split(".")):
        data = {part: data}
    check_values(data, reference=data)


def compose_many(jobs: list[list[str]]):
    """Yield (overrides, cfg, reference) per job. Hydra composes each distinct set of group
    choices once (that is the reference: the job's typed defaults); a job's value overrides
    are then applied to a copy of it as Hydra applies them, so a sweep of hundreds of cells
    validates in seconds."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    parser = OverridesParser.create()
    refs: dict[tuple, DictConfig] = {}
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        for job in jobs:
            check_group_choices(job)
            choices = tuple(o for o in job if is_group_choice(o))
            try:
                if choices not in refs:
                    refs[choices] = hydra_compose(config_name="config", overrides=list(choices))
                cfg = copy.deepcopy(refs[choices])
                for o in parser.parse_overrides([o for o in job if not is_group_choice(o)]):
                    key = o.key_or_group
                    if o.is_delete():
                        OmegaConf.set_struct(cfg, False)
                        node, _, leaf = key.rpartition(".")
                        parent = OmegaConf.select(cfg, node) if node else cfg
                        if parent is None or leaf not in parent:
                            raise ConfigError(f"~{key}: no such key to delete")
                        del parent[leaf]
                        OmegaConf.set_struct(cfg, True)
                        continue
                    check_key(o, cfg)
                    canonical_override(o, cfg)
                    OmegaConf.update(cfg, key, o.value(), merge=True,
                                     force_add=o.is_add() or o.is_force_add())
                OmegaConf.to_container(cfg, resolve=True)  # interpolation errors surface here
            except (HydraException, OmegaConfBaseException) as err:
                raise ConfigError(" ".join(str(err).split())[:400]) from None
            yield job, cfg, refs[choices]


_MISSING = object()
# the groups whose every key is part of the result key (`dac.analysis.results.result_config`):
# a key added under one of them that no code reads would change the result key, and the
# table's or the network's, and fly the same thing
RESULT_GROUPS = ("mdp", "correction", "cas", "sim")


def config_keys(cfg) -> list[str]:
    """Every dotted key of `cfg` (nodes and leaves; list items not)."""
    out = []

    def walk(node, prefix):
        for k in node:
            out.append(prefix + str(k))
            try:
                child = node._get_node(k)
            except Exception:  # noqa: BLE001
                continue
            if isinstance(child, DictConfig):
                walk(child, prefix + str(k) + ".")

    walk(cfg, "")
    return out


def did_you_mean(key: str, cfg) -> str:
    """" (did you mean a, b?)" from the keys of `cfg` close to `key`, or ""."""
    import difflib

    keys = [k for k in config_keys(cfg) if not k.startswith("hydra")]
    near = difflib.get_close_matches(key, keys, n=3, cutoff=0.75)
    if not near:  # the leaf alone (a typo in a parent: mdp.rewrd.w_conflict)
        leaf = key.rsplit(".", 1)[-1]
        near = [k for k in difflib.get_close_matches(
            leaf, [k.rsplit(".", 1)[-1] for k in keys], n=3, cutoff=0.8)]
        near = [k for k in keys if k.rsplit(".", 1)[-1] in near][:3]
    return f" (did you mean {', '.join(near)}?)" if near else ""


def check_key(override, cfg) -> None:
    """ConfigError for a value override of a key `cfg` does not have (naming the nearest
    keys), and for a `+key` / `++key` adding a key under a result group (`RESULT_GROUPS`)
    that its composed config does not have: no code reads it, yet it would change the
    result key. Other keys may be added with `+`."""
    key = override.key_or_group
    exists = OmegaConf.select(cfg, key, default=_MISSING, throw_on_missing=False) \
        is not _MISSING
    added = override.is_add() or override.is_force_add()
    if exists:
        return
    group = key.split(".", 1)[0]
    hint = did_you_mean(key, cfg)
    if added and group in RESULT_GROUPS:
        raise ConfigError(
            f"{override.input_line}: no key {key} in the {group} config{hint}; keys cannot be "
            f"added under {', '.join(RESULT_GROUPS)}: no code reads such a key, yet it would "
            "change the result key (and the table's or network's)")
    if not added:
        add = "" if group in RESULT_GROUPS else f"; to add one: +{override.input_line}"
        raise ConfigError(f"{override.input_line}: no such key in the config{hint}{add}")


def is_group_choice(override: str) -> bool:
    """Whether `override` picks a config-group option (`mdp=small`, `experiment=smoke`)."""
    if "=" not in override:
        return False
    key = override.split("=", 1)[0].lstrip("+~")
    return "." not in key and (CONF_DIR / key).is_dir()


def cells(overrides: list[str], multirun: bool) -> list[list[str]]:
    """The override list of every job of the command line (one for a single run). A range
    the sweeper samples itself (`interval(lo, hi)`) is checked at both ends, so every job
    below stands for a corner of the range rather than a job that will run."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import Glob, IntervalSweep
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as err:
        text = " ".join(str(err).split())[:400]
        raise ConfigError(f"cannot parse the overrides: {text}") from None
    axes = []
    for o in parsed:
        key = o.get_key_element()
        if not o.is_sweep_override():
            axes.append([o.input_line])
            continue
        if not multirun:
            raise ConfigError(f"{o.input_line}: a sweep needs --multirun (-m)")
        value = o.value()
        if isinstance(value, IntervalSweep):
            if not value.start < value.end:
                raise ConfigError(f"{o.input_line}: the interval needs lo < hi "
                                  f"(got {value.start:g}, {value.end:g})")
            axes.append([f"{key}={v!r}" for v in (value.start, value.end)])
            continue
        if isinstance(value, Glob):
            values = value.filter(group_options(key.lstrip("+~")))
        else:
            values = list(o.sweep_string_iterator())
        if not values:
            raise ConfigError(f"{o.input_line}: the sweep has no values")
        axes.append([f"{key}={v}" for v in values])
    return [list(c) for c in itertools.product(*axes)]
