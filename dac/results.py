"""Result files: one parquet per job, tidy rows, the config kept beside the numbers.

Each file holds the rows of one experiment cell (`run_experiment`), plus
- columns `choice_<group>` for every config-group choice (cas, mdp, sim, ...) and
  `overrides` (the job's command-line overrides, space-separated), so a row can be traced;
- the fully resolved config as YAML in the parquet metadata under `dac.config`.

`load_results(root)` reads every parquet under a folder back into one DataFrame;
`airspace_table(df)` gives mean and standard error over seeds per (cas, rate), with D_TV
against No CAS at the same rate and seed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from omegaconf import OmegaConf

from dac import metrics
from dac.artifacts import atomic_write

CONFIG_KEY = b"dac.config"

AIRSPACE_COLUMNS = ("cas", "rate", "seed", "duration_s", "nmac_paper", "nmac_events_per_fh",
                    "route_len_norm", "alert_frac", "flight_hours", "flights_created",
                    "flights_arrived", "mean_airborne", *metrics.ENCOUNTER_BINS, "wall_s")
STRESS_COLUMNS = ("cas", "n_aircraft", "seed", "episodes", "p_nmac", "p_nmac_se",
                  "severity_mean", "v_closing_ratio", "resolution_time_s", "wall_s")
ALERTS_COLUMNS = ("cas", "n_intruders", "samples", "alert_freq")
COLUMNS = {"airspace": AIRSPACE_COLUMNS, "stress": STRESS_COLUMNS, "alerts": ALERTS_COLUMNS}


def with_config_columns(df: pd.DataFrame, choices: dict, overrides: list[str]) -> pd.DataFrame:
    """Add `choice_<group>` columns and the `overrides` string to every row."""
    df = df.copy()
    for group, option in sorted(choices.items()):
        if "/" in group or group.startswith("hydra"):
            continue  # Hydra's own groups (launcher, sweeper, ...)
        df[f"choice_{group}"] = "" if option is None else str(option)
    df["overrides"] = " ".join(overrides)
    return df


def write_parquet(df: pd.DataFrame, path, cfg=None) -> Path:
    """Write `df` to `path` atomically, with the resolved config in the metadata."""
    path = Path(path)
    table = pa.Table.from_pandas(df, preserve_index=False)
    if cfg is not None:
        meta = dict(table.schema.metadata or {})
        meta[CONFIG_KEY] = OmegaConf.to_yaml(cfg, resolve=True).encode()
        table = table.replace_schema_metadata(meta)
    with atomic_write(path) as tmp:
        pq.write_table(table, tmp)
    return path


def read_config(path):
    """The resolved config a result file was written with (an OmegaConf DictConfig)."""
    meta = pq.read_schema(path).metadata or {}
    return OmegaConf.create(meta[CONFIG_KEY].decode()) if CONFIG_KEY in meta else None


def is_complete(path, cfg) -> bool:
    """Whether `path` holds a readable result written with the same config as `cfg` (so an
    interrupted sweep, run again, can skip the cell). The sweep's name does not count."""
    path = Path(path)
    if not path.exists():
        return False
    try:
        stored = read_config(path)
        rows = pq.read_metadata(path).num_rows
    except Exception:
        return False
    if stored is None or rows == 0:
        return False
    current = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for c in (stored, current):
        c.pop("sweep_id", None)
    return OmegaConf.to_yaml(stored) == OmegaConf.to_yaml(current)


def load_results(root, pattern: str = "**/*.parquet") -> pd.DataFrame:
    """Every result file under `root`, concatenated, with a `path` column."""
    frames = []
    for path in sorted(Path(root).glob(pattern)):
        df = pd.read_parquet(path)
        df["path"] = str(path)
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def add_d_tv(df: pd.DataFrame, reference: str = "nocas") -> pd.DataFrame:
    """Add `d_tv`: total variation between a row's encounter distribution and the reference
    CAS's at the same rate and seed (common random numbers make the pairing meaningful)."""
    bins = list(metrics.ENCOUNTER_BINS)
    ref = df[df["cas"] == reference].drop_duplicates(["rate", "seed"]).set_index(["rate", "seed"])
    out = df.copy()
    d_tv = []
    for _, row in out.iterrows():
        key = (row["rate"], row["seed"])
        d_tv.append(metrics.total_variation(row[bins].to_numpy(float),
                                            ref.loc[key, bins].to_numpy(float))
                    if key in ref.index else np.nan)
    out["d_tv"] = d_tv
    return out


def airspace_table(df: pd.DataFrame, values=("nmac_paper", "nmac_events_per_fh",
                                             "route_len_norm", "d_tv", "alert_frac")):
    """Mean and standard error over seeds per (cas, rate): columns `<value>` and
    `<value>_se`, plus `seeds`."""
    if "d_tv" in values and "d_tv" not in df:
        df = add_d_tv(df)
    rows = []
    for (cas, rate), g in df.groupby(["cas", "rate"], sort=True):
        row = {"cas": cas, "rate": rate, "seeds": g["seed"].nunique()}
        for v in values:
            row[v], row[f"{v}_se"] = metrics.mean_se(g[v])
        rows.append(row)
    return pd.DataFrame(rows)


def network_spread(df: pd.DataFrame, value: str = "nmac_paper") -> pd.DataFrame:
    """Variance decomposition of a corrected CAS's `value` over trained networks
    (`train_seed`) x traffic seeds (`seed`), per (cas, rate): a two-way crossed random-effects
    ANOVA without replication. Columns: networks, seeds, mean, se (over every row), se_networks
    (s.e. of the network means), se_traffic (of the traffic-seed means), var_networks and
    var_traffic (the variance components, >= 0), var_residual, and `dominant`."""
    rows = []
    if "train_seed" not in df:
        return pd.DataFrame(rows)
    d = df[df["train_seed"].notna()]
    for (cas, rate), g in d.groupby(["cas", "rate"], sort=True):
        x = g.pivot_table(index="train_seed", columns="seed", values=value, aggfunc="mean")
        x = x.dropna(axis=1).to_numpy(float)
        n_net, n_seed = x.shape
        mean, se = metrics.mean_se(x.ravel())
        row = {"cas": cas, "rate": rate, "networks": n_net, "seeds": n_seed, "mean": mean,
               "se": se}
        if n_net > 1 and n_seed > 1:
            net_means, seed_means = x.mean(axis=1), x.mean(axis=0)
            resid = x - net_means[:, None] - seed_means[None, :] + x.mean()
            ms_net = n_seed * net_means.var(ddof=1)
            ms_seed = n_net * seed_means.var(ddof=1)
            ms_res = (resid**2).sum() / ((n_net - 1) * (n_seed - 1))
            row.update(se_networks=float(net_means.std(ddof=1) / np.sqrt(n_net)),
                       se_traffic=float(seed_means.std(ddof=1) / np.sqrt(n_seed)),
                       var_networks=max(0.0, (ms_net - ms_res) / n_seed),
                       var_traffic=max(0.0, (ms_seed - ms_res) / n_net),
                       var_residual=float(ms_res))
            row["dominant"] = ("networks" if row["var_networks"] > row["var_traffic"]
                               else "traffic")
        rows.append(row)
    return pd.DataFrame(rows)
