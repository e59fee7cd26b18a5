"""Searches over config values (e.g. the reward weights) with Hydra's Optuna sweeper.

A search job is an ordinary `dac.run` job whose config has a `search` block
(`experiment=reward_search`):

- `run_seeds` runs the experiment once per traffic seed of `search.seeds`, one after another,
  and concatenates their rows (one file per trial, one row per seed);
- `objectives` is what the job returns to the sweeper: the mean over those rows of each
  `search.objectives` column (e.g. NMAC rate and normalised route length), in order;
- `trial_table` / `write_trial_table` turn the Optuna study (its storage) into a tidy table,
  one row per trial (number, state, objective means, the `search.columns` values, Pareto flag),
  written beside the sweep as `trials.parquet` through `dac.analysis.results.write_parquet`.

The sweeper side (storage folder, trial 0 at the config's values, the table after the sweep)
is `hydra_plugins.dac_optuna_sweeper`, which calls into this module. Without a `search` block
every function here leaves a job as it was (one seed, nothing returned).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf, open_dict

from dac.core.config import ConfigError, require

TRIALS_FILE = "trials.parquet"


def settings(cfg) -> DictConfig | None:
    """The `search` block of a config, or None for an ordinary job."""
    return OmegaConf.select(cfg, "search", default=None)


def seeds(cfg) -> list[int]:
    """The traffic seeds of a job: `search.seeds`, or just `seed`."""
    s = settings(cfg)
    if s is None or s.get("seeds") is None:
        return [int(cfg.seed)]
    values = list(s.seeds)
    require(len(values) > 0 and all(isinstance(v, int) for v in values), "search.seeds",
            "must be a non-empty list of integer seeds", values)
    return values


def objective_names(cfg) -> list[str]:
    s = settings(cfg)
    names = list(s.objectives) if s is not None and s.get("objectives") is not None else []
    require(len(names) > 0, "search.objectives", "must name at least one result column", names)
    return [str(n) for n in names]


def check(cfg) -> None:
    """Fail before anything runs on a bad `search` block (seeds, objective names)."""
    if settings(cfg) is None:
        return
    seeds(cfg)
    from dac.analysis.results import COLUMNS

    valid = COLUMNS.get(str(cfg.sim.name))
    if valid is None:
        return
    numeric = [c for c in valid if c not in ("cas",)]
    for name in objective_names(cfg):
        if name not in numeric:
            raise ConfigError(f"search.objectives: {name!r} is not a {cfg.sim.name} result "
                              f"column; valid: {', '.join(numeric)}")


def run_seeds(cfg, run: Callable[[DictConfig], pd.DataFrame]) -> pd.DataFrame:
    """`run(cfg)`'s rows for every seed of `seeds(cfg)` (the config's `seed` replaced),
    one after another, concatenated in seed order."""
    check(cfg)
    if settings(cfg) is None:
        return run(cfg)
    frames = []
    for seed in seeds(cfg):
        c = cfg.copy()
        with open_dict(c):
            c.seed = int(seed)
        frames.append(run(c))
    return pd.concat(frames, ignore_index=True)


def objectives(cfg, df: pd.DataFrame) -> tuple[float, ...] | None:
    """The job's return value for the sweeper: the mean over the rows (seeds) of each
    `search.objectives` column; None for an ordinary job."""
    if settings(cfg) is None:
        return None
    out = []
    for name in objective_names(cfg):
        if name not in df:
            raise ConfigError(f"search.objectives: {name!r} is not a column of the result; "
                              f"valid: {', '.join(map(str, df.columns))}")
        out.append(float(df[name].astype(float).mean()))
    return tuple(out)


# ---------------------------------------------------------------- trial table ------------

def pareto_mask(values: np.ndarray) -> np.ndarray:
    """Rows (n, k) not dominated by any other row (every objective minimised); rows with a
    non-finite value are never on the front."""
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v).all(axis=1)
    keep = ok.copy()
    for i in np.flatnonzero(ok):
        other = v[ok]
        keep[i] = not np.any((other <= v[i]).all(axis=1) & (other < v[i]).any(axis=1))
    return keep


def column_name(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def trial_table(trials, objectives: list[str], directions: list[str], cfg,
                searched: list[str]) -> pd.DataFrame:
    """Tidy rows of Optuna `trials` (FrozenTrial): trial, state, `<objective>_mean` columns,
    the `search.columns` values (a searched key takes the trial's value, else the config's),
    each searched key under its last name component, seeds, trial_wall_s (s), pareto."""
    s = settings(cfg)
    columns = dict(s.get("columns") or {}) if s is not None else {}
    for key in searched:
        if key not in columns.values():
            columns.setdefault(column_name(key), key)
    sign = np.array([-1.0 if str(d).lower().endswith("maximize") else 1.0 for d in directions])
    rows = []
    for t in trials:
        values = list(t.values) if t.values is not None else [np.nan] * len(objectives)
        row = {"trial": int(t.number), "state": t.state.name}
        for name, v in zip(objectives, values, strict=True):
            row[f"{name}_mean"] = float(v) if v is not None else np.nan
        for col, key in columns.items():
            row[col] = t.params.get(key, OmegaConf.select(cfg, key, default=None))
        row["seeds"] = ",".join(map(str, seeds(cfg)))
        row["n_seeds"] = len(seeds(cfg))
        row["trial_wall_s"] = (t.duration.total_seconds() if t.duration is not None
                               else np.nan)
        row["datetime_start"] = str(t.datetime_start or "")
        row["datetime_complete"] = str(t.datetime_complete or "")
        rows.append(row)
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    vals = df[[f"{n}_mean" for n in objectives]].to_numpy(float) * sign
    complete = (df["state"] == "COMPLETE").to_numpy()
    front = np.zeros(len(df), bool)
    front[complete] = pareto_mask(vals[complete])
    df["pareto"] = front
    return df


def study_config(cfg, searched: list[str]) -> dict:
    """What the results of a search's trials depend on besides the searched keys: the cell's
    result config (`dac.analysis.results.cell_config`) less the searched keys. A study
    continues only under the same one (else `study_mismatch` refuses it)."""
    import json

    from dac.analysis.results import cell_config
    from dac.core.config import without

    # JSON-safe (Optuna keeps it as a user attribute)
    return json.loads(json.dumps(without(cell_config(cfg), searched)))


def _leaves(tree, prefix=""):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, f"{prefix}{k}.")
    else:
        yield prefix.rstrip("."), tree


def study_mismatch(stored: dict, current: dict) -> list[str]:
    """The dotted keys whose values differ between two `study_config`s."""
    a, b = dict(_leaves(stored)), dict(_leaves(current))
    return sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))


def write_trial_table(study, objectives: list[str], directions: list[str], cfg,
                      searched: list[str], path) -> pd.DataFrame:
    """`trial_table` of an Optuna study written to `path` (parquet, atomically, with `cfg`
    in its metadata); returns the table."""
    from dac.analysis.results import write_parquet

    df = trial_table(study.get_trials(deepcopy=False), objectives, directions, cfg, searched)
    df["study"] = study.study_name
    write_parquet(df, path, cfg)
    return df
