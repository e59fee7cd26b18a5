"""Result files: one parquet per job, tidy rows, the config and its keys beside the numbers.

Each file holds the rows of one experiment cell (`run_experiment`), plus
- columns `choice_<group>` for every config-group choice (cas, mdp, sim, ...) and
  `overrides` (the job's command-line overrides, space-separated), so a row can be traced;
- columns `result_key`, `table_key`, `network_key`: hashes of what determined the result
  (`result_keys(cfg)`), also in the metadata under `dac.keys` (JSON, with the key configs);
- columns `code_commit`, `code_dirty`, `dac_version`: the code that flew the row
  (`dac.core.provenance`), part of no key;
- the fully resolved config as YAML in the parquet metadata under `dac.config`.

A cell is complete (`is_complete`) when its parquet is readable and its `result_key` matches
the current config's: the config less what does not change a result (paths, Hydra, launcher,
progress bars, thread counts, the study's bookkeeping, the sweep's name), plus the key of the
Q table (with `dac.table.vi.MODEL_VERSION`) and of the correction network the CAS flies.

`load_results(root)` reads every parquet under a folder into one DataFrame; it reports every
unreadable file and fails (`strict=False`: skips them with a warning); a missing folder or
one without results is an error that names it. The analysis (variants, repeats, D_TV,
summary tables) is in `dac.analysis.summary`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from omegaconf import OmegaConf

from dac.core.artifacts import atomic_write, config_hash
from dac.core.config import NON_RESULT_KEYS, without
from dac.core.provenance import code_state
from dac.sim import metrics

CONFIG_KEY = b"dac.config"
KEYS_KEY = b"dac.keys"
KEY_COLUMNS = ("result_key", "table_key", "network_key")
# a run's time series (dac.sim.record) lies beside its row as <sim>_timeseries.parquet; the
# result loaders skip these files (dac.analysis.summary.load_timeseries reads them)
SERIES_SUFFIX = "_timeseries.parquet"

AIRSPACE_COLUMNS = ("cas", "rate", "seed", "duration_s", "nmac_paper", "nmac_events_per_fh",
                    "route_len_norm", "alert_frac", "flight_hours", "flights_created",
                    "flights_arrived", "mean_airborne", *metrics.ENCOUNTER_BINS,
                    "locked_pairs", "locked_mean_s", "locked_excess_frac", "wall_s")
STRESS_COLUMNS = ("cas", "n_aircraft", "seed", "episodes", "p_nmac", "p_nmac_se",
                  "severity_mean", "v_closing_ratio", "resolution_time_s", "wall_s")
ALERTS_COLUMNS = ("cas", "n_intruders", "samples", "alert_freq")
COLUMNS = {"airspace": AIRSPACE_COLUMNS, "stress": STRESS_COLUMNS, "alerts": ALERTS_COLUMNS}

# sub-folder of a study's sweep folder holding the evaluation-weight selection runs (held-out
# traffic seeds, several cas.w_c): inputs to a choice, not results to report beside the rest
WC_SELECTION_DIR = "wc_selection"
# keys added after results had been made: at their default value (which flies exactly what
# was flown before the key existed) they are left out of the result config, so those results
# keep their result_key; any other value is part of it
# (the chooser's default is also left out of the network key: correction.policy)
DEFAULT_FREE_KEYS = {
    "cas.q_dtype": "float64", "correction.dqn.chooser": "joint",
    # the paper's MLP (dac.correction.network.NETWORKS; only correction=attention sets it)
    "correction.dqn.network": "mlp",
    # the corrected CAS's network forward: torch, what every earlier corrected result flew
    "cas.forward": "torch",
    # perfect surveillance and every flight equipped (dac.sim.surveillance)
    "sim.surveillance": {"name": "ideal", "pos_sigma_m": 0.0, "heading_sigma_deg": 0.0,
                         "speed_sigma_ms": 0.0, "latency_steps": 0, "dropout_p": 0.0,
                         "hold_steps": 0},
    "sim.equipage": {"fraction": 0.0},
    # the correction's training environment: the paper's ring (dac.correction.env)
    "correction.env.kind": "ring",
}
# CAS options that fly no solved table (every other one is keyed by the table it reads)
TABLE_FREE_CAS = ("nocas", "mvp")
# what a cell flying no table still reads of `mdp`: the simulator's step and advisory turn
# rates (dac.sim.traffic.Kinematics, MVP's rate limit)
KINEMATIC_MDP_KEYS = ("dt", "turn_rates_deg_s")


class ResultsError(RuntimeError):
    """Results that cannot be used as they are: a missing or empty folder, unreadable files."""


def _get(tree: dict, dotted: str):
    for p in dotted.split("."):
        if not isinstance(tree, dict) or p not in tree:
            return None
        tree = tree[p]
    return tree


def result_config(cfg) -> dict:
    """The resolved config less `dac.core.config.NON_RESULT_KEYS` and the `DEFAULT_FREE_KEYS`
    that hold their default (a plain dict)."""
    data = cfg if isinstance(cfg, dict) else OmegaConf.to_container(cfg, resolve=True)
    data = without(data, NON_RESULT_KEYS)
    return without(data, [k for k, v in DEFAULT_FREE_KEYS.items() if _get(data, k) == v])


def flies_table(cfg) -> bool:
    return str(cfg.cas.name) not in TABLE_FREE_CAS


def flies_network(cfg) -> bool:
    return str(cfg.cas.name).startswith("corrected_")


def result_keys(cfg) -> dict:
    """Hashes of what determines the result of `cfg` (nothing is built or loaded):
    `table_key` (the Q table's artifact key, with MODEL_VERSION; "" for a CAS without a
    table), `network_key` (the correction network flown; "" for none) and `result_key`
    over the result config and both."""
    from dac.table.vi import table_key

    table = config_hash(table_key(OmegaConf.to_container(cfg.mdp, resolve=True))) \
        if flies_table(cfg) else ""
    network = ""
    if flies_network(cfg):
        from dac.correction.policy import flown_network_key

        network = config_hash(flown_network_key(cfg))
    result = config_hash({"config": cell_config(cfg), "table": table, "network": network})
    return {"result_key": result, "table_key": table, "network_key": network}


def cell_name(cfg) -> str:
    """The cell's one-line name in progress and skip messages."""
    head = f"{cfg.sim.name} cas={cfg.cas.name} seed={cfg.seed}"
    if str(cfg.sim.name) == "airspace":
        head += f" rate={cfg.rate:g}"
    return head


def cell_config(cfg) -> dict:
    """`result_config` less what the cell's CAS does not fly: of `mdp` only the kinematic
    keys for a CAS without a table (No CAS, MVP), no `correction` for a CAS without a network
    (the table's and the network's own keys stand for the rest)."""
    data = result_config(cfg)
    if not flies_table(cfg) and isinstance(data.get("mdp"), dict):
        data["mdp"] = {k: data["mdp"][k] for k in KINEMATIC_MDP_KEYS if k in data["mdp"]}
    if not flies_network(cfg):
        data.pop("correction", None)
    return data


def with_config_columns(df: pd.DataFrame, choices: dict, overrides: list[str],
                        keys: dict | None = None) -> pd.DataFrame:
    """Add `choice_<group>` columns, the `overrides` string, the key columns and the code's
    provenance (`code_commit`, `code_dirty`, `dac_version`) to every row."""
    df = df.copy()
    for group, option in sorted(choices.items()):
        if "/" in group or group.startswith("hydra"):
            continue  # Hydra's own groups (launcher, sweeper, ...)
        df[f"choice_{group}"] = "" if option is None else str(option)
    df["overrides"] = " ".join(overrides)
    for k, v in (keys or {}).items():
        df[k] = v
    for k, v in code_state().items():
        df[k] = v
    return df


def write_parquet(df: pd.DataFrame, path, cfg=None, keys: dict | None = None) -> Path:
    """Write `df` to `path` atomically, with the resolved config and the keys in the metadata."""
    path = Path(path)
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    if cfg is not None:
        meta[CONFIG_KEY] = OmegaConf.to_yaml(cfg, resolve=True).encode()
    if keys is not None:
        meta[KEYS_KEY] = json.dumps(keys, sort_keys=True).encode()
    table = table.replace_schema_metadata(meta)
    with atomic_write(path) as tmp:
        pq.write_table(table, tmp)
    return path


def read_config(path):
    """The resolved config a result file was written with (an OmegaConf DictConfig)."""
    meta = pq.read_schema(path).metadata or {}
    return OmegaConf.create(meta[CONFIG_KEY].decode()) if CONFIG_KEY in meta else None


def read_keys(path) -> dict | None:
    """The result, table and network keys stored in a result file (None if absent)."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta[KEYS_KEY].decode()) if KEYS_KEY in meta else None


def stored_state(path, keys: dict) -> str:
    """Why the file at `path` is or is not the result of `keys`: "missing", "unreadable",
    "empty", "no keys" (written before keys were stored), "changed: <what>" or "complete"."""
    path = Path(path)
    if not path.exists():
        return "missing"
    try:
        stored = read_keys(path)
        rows = pq.read_metadata(path).num_rows
    except Exception:
        return "unreadable"
    if rows == 0:
        return "empty"
    if stored is None:
        return "no keys"
    changed = [k.removesuffix("_key") for k in KEY_COLUMNS if k != "result_key"
               and stored.get(k) != keys.get(k)]
    if stored.get("result_key") != keys.get("result_key"):
        return "changed: " + (", ".join(changed) if changed else "config")
    return "complete"


def wants_series(cfg) -> bool:
    """Whether the cell writes a time series (an airspace run with sim.timeseries.every_s)."""
    return bool(cfg.sim.get("timeseries", {}).get("every_s", 0))


def series_path(path) -> Path:
    """The time series beside the result file at `path`."""
    path = Path(path)
    return path.with_name(path.name.removesuffix(".parquet") + SERIES_SUFFIX)


def cell_state(cfg, path, keys: dict) -> str:
    """`stored_state` of a cell's result file, and "complete, but its time series is
    missing" where the cell wants one (the check a job and the launching process make)."""
    state = stored_state(path, keys)
    if state == "complete" and wants_series(cfg) and not series_path(path).exists():
        return "complete, but its time series is missing"
    return state


def is_complete(path, cfg) -> bool:
    """Whether `path` holds a readable result of the same result key as `cfg`."""
    return stored_state(path, result_keys(cfg)) == "complete"


def parquet_files(root) -> list[Path]:
    root = Path(root)
    if root.is_file():
        return [root]
    return sorted(root.rglob("*.parquet")) if root.is_dir() else []


def read_results(root, pattern: str = "**/*.parquet", strict: bool = True,
                 columns: list[str] | None = None) -> list[tuple[Path, pd.DataFrame]]:
    """(path, frame with a `path` column) of every result file under `root` (or the file).

    A missing `root`, or one without any parquet file, raises ResultsError naming it. Every
    file that cannot be read is reported on stderr; with `strict` (the default) the load
    then fails, listing them, else they are skipped with a warning."""
    root = Path(root)
    if not root.exists():
        raise ResultsError(f"results folder {root} does not exist")
    files = [root] if root.is_file() else sorted(root.glob(pattern))
    if not pattern.endswith(SERIES_SUFFIX):
        files = [f for f in files if not f.name.endswith(SERIES_SUFFIX)]
    if not files:
        raise ResultsError(f"no result files (*.parquet) under {root}")
    out, bad = [], []
    for path in files:
        try:
            df = pd.read_parquet(path, columns=columns)
        except Exception as err:
            bad.append(path)
            print(f"[{'error' if strict else 'warn'}] cannot read {path}: "
                  f"{type(err).__name__}: {' '.join(str(err).split())[:200]}",
                  file=sys.stderr, flush=True)
            continue
        out.append((path, df.assign(path=str(path))))
    if bad and strict:
        raise ResultsError(f"{len(bad)} unreadable result file(s) under {root}: "
                           f"{', '.join(str(b) for b in bad[:5])}{' ...' if len(bad) > 5 else ''}"
                           "; rerun the sweep (it redoes them) or delete them, or load with "
                           "strict=False to skip them")
    if bad:
        print(f"[warn] skipped {len(bad)} unreadable file(s) under {root}", file=sys.stderr,
              flush=True)
    return out


def load_results(root, pattern: str = "**/*.parquet", strict: bool = True,
                 columns: list[str] | None = None) -> pd.DataFrame:
    """Every result file under `root`, concatenated, with a `path` column (errors as
    `read_results`: a missing or empty folder, unreadable files unless `strict=False`)."""
    frames = [df for _, df in read_results(root, pattern, strict, columns)]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
