"""Config composition and validation shared by every entry point.

`compose(overrides)` gives the same config as the command line does, for notebooks and
tests; `validate_*` turn bad values into errors that name the key and the allowed range.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


class ConfigError(ValueError):
    """A config value the study cannot run with; the message names the key."""


def compose(overrides: list[str] | None = None) -> DictConfig:
    """Compose the root config with Hydra overrides, outside of a Hydra app."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    overrides = list(overrides or [])
    check_overrides(overrides)
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=overrides)


def group_options(group: str) -> list[str]:
    """The option names of a config group (the yaml files in conf/<group>/)."""
    folder = CONF_DIR / group
    return sorted(p.stem for p in folder.glob("*.yaml") if not p.stem.startswith("_"))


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


# top-level numeric keys checked on the command line, before a sweep launches any job:
# key -> (type, lower bound exclusive or None, what it is)
NUMERIC_KEYS = {
    "rate": (float, 0.0, "take-off rate, flights per km^2 per hour, > 0"),
    "seed": (int, None, "integer seed"),
}


def _sweep_values(value: str) -> list[str]:
    """The values of a command-line override: a comma list, or a Hydra range(a, b[, step])."""
    value = value.strip()
    if value.startswith("range(") and value.endswith(")"):
        args = [int(float(a)) for a in value[6:-1].split(",")]
        return [str(v) for v in range(*args)]
    if value.startswith(("choice(", "glob(", "interval(")):
        return []
    return [v.strip() for v in value.split(",")]


def check_overrides(overrides: list[str]) -> None:
    """Fail on bad command-line values (unknown group option, rate=-5, rate=abc, seed=x)
    before Hydra launches any job, naming the key and what it accepts."""
    check_group_choices(overrides)
    for item in overrides:
        if "=" not in item:
            continue
        key, value = item.lstrip("+").split("=", 1)
        if key not in NUMERIC_KEYS:
            continue
        kind, lower, what = NUMERIC_KEYS[key]
        try:
            values = _sweep_values(value)
        except ValueError:
            raise ConfigError(
                f"{key}={value!r}: not a valid value or range; expected {what}") from None
        for v in values:
            try:
                number = kind(v) if kind is float else int(v)
            except ValueError:
                raise ConfigError(f"{key}={v!r}: not a number; expected {what}") from None
            if lower is not None and not number > lower:
                raise ConfigError(f"{key}={v!r}: out of range; expected {what}")


def require(cond: bool, key: str, message: str, value) -> None:
    """Raise a ConfigError naming `key` unless `cond` holds."""
    if not cond:
        raise ConfigError(f"{key}={value!r}: {message}")


def subtree(cfg: DictConfig, key: str) -> dict:
    """A resolved plain-dict copy of one config subtree (what an artifact is keyed by)."""
    return OmegaConf.to_container(cfg[key], resolve=True)
