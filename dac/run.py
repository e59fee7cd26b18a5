"""`python -m dac.run [overrides]`: run one experiment cell, write one parquet file.

    python -m dac.run sim=airspace cas=vicas_multi rate=40 seed=0
    python -m dac.run -m cas=all rate=5,10,20,40,60 seed=0,1,2
    python -m dac.run sim=stress cas=vicas_closest

Validates the config (and the CAS name) before anything runs, dispatches to
`dac.sim.run_experiment`, writes `<sim.name>.parquet` atomically into the Hydra job directory
(config choices and overrides as columns, the resolved config in the metadata) and prints a
one-line summary. `cas=all` expands to every option of the `cas` config group (and turns on
multirun). A job with a `search` block (`experiment=reward_search`) runs each of its
`search.seeds` and returns the objective means to the sweeper (`dac.search`).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from dac import results, search
from dac.config import CONF_DIR, ConfigError, check_overrides, group_options
from dac.sim import run_experiment

SUMMARY = {
    "airspace": ("nmac_paper", "nmac_events_per_fh", "route_len_norm", "alert_frac",
                 "mean_airborne", "wall_s"),
    "stress": ("n_aircraft", "p_nmac", "severity_mean", "v_closing_ratio", "wall_s"),
    "alerts": ("n_intruders", "alert_freq"),
}


def expand_all(argv: list[str]) -> list[str]:
    """Replace `cas=all` by the comma list of every CAS option (multirun turned on)."""
    out = []
    expanded = False
    for arg in argv:
        if arg == "cas=all":
            arg = "cas=" + ",".join(group_options("cas"))
            expanded = True
        out.append(arg)
    if expanded and not ({"-m", "--multirun"} & set(out)):
        out.insert(0, "--multirun")
    return out


def summary_line(cfg, df: pd.DataFrame, path: Path) -> str:
    name = str(cfg.sim.name)
    head = f"{name} cas={cfg.cas.name} seed={cfg.seed}"
    if name == "airspace":
        head += f" rate={cfg.rate:g}"
    keys = [k for k in SUMMARY.get(name, ()) if k in df]
    if len(df) == 1:
        parts = [f"{k}={df[k].iloc[0]:.4g}" for k in keys]
    else:
        parts = [f"{k}=[{' '.join(f'{v:.4g}' for v in df[k])}]" for k in keys]
        parts.insert(0, f"rows={len(df)}")
    return f"{head}: {' '.join(parts)} -> {path}"


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> tuple[float, ...] | None:
    """Hydra's task function; returns the search objectives (None for an ordinary job)."""
    hc = HydraConfig.get()
    path = Path(hc.runtime.output_dir) / f"{cfg.sim.name}.parquet"
    if results.is_complete(path, cfg):
        print(f"{cfg.sim.name} cas={cfg.cas.name} seed={cfg.seed}: complete, skipped -> {path}",
              flush=True)
        return search.objectives(cfg, pd.read_parquet(path))
    try:
        df = search.run_seeds(cfg, run_experiment)  # run_experiment(cfg) without `search`
    except ConfigError as err:
        sys.exit(f"error: {err}")
    df = results.with_config_columns(df, dict(hc.runtime.choices), list(hc.overrides.task))
    if "train_seed" in cfg.cas:      # corrected CAS: which network flew, at which weight
        df["train_seed"] = int(cfg.cas.train_seed)
        df["w_c"] = float(cfg.cas.w_c)
    results.write_parquet(df, path, cfg)
    print(summary_line(cfg, df, path), flush=True)
    return search.objectives(cfg, df)


def cli() -> None:
    sys.argv[1:] = expand_all(sys.argv[1:])
    try:
        check_overrides(sys.argv[1:])
    except ConfigError as err:
        sys.exit(f"error: {err}")
    main()


if __name__ == "__main__":
    cli()
