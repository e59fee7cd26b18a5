"""`python -m dac.run [overrides]`: run one experiment cell, write one parquet file.

    python -m dac.run sim=airspace cas=vicas_multi rate=40 seed=0
    python -m dac.run -m cas=all rate=5,10,20,40,60 seed=0,1,2
    python -m dac.run sim=stress cas=vicas_closest

Every cell of the command line is composed and validated before any job starts (a bad value:
one line naming the key and its allowed range, exit code 2). Each job dispatches to
`dac.sim.run_experiment`, writes `<sim.name>.parquet` atomically into its Hydra job folder
(config choices, overrides and result keys as columns, the resolved config and the keys in
the metadata) and prints a one-line summary. A single run's folder is
`<paths.outputs>/runs/<date>/<time>_<sim>_<cas>_rate<rate>_seed<seed>_<pid>-<token>`; a
multirun's is `<paths.multirun>/<sweep_id>/<overrides>`, and a cell whose parquet holds the
same result key is skipped (resume). `cas=all` expands to every option of the `cas` group
(and turns on multirun). SIGINT/SIGTERM end the launcher's workers too. A job with a
`search` block (`experiment=reward_search`) runs each of its `search.seeds` and returns
the objective means to the sweeper (`dac.analysis.search`).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, open_dict

from dac.analysis import results, search
from dac.analysis.results import cell_name
from dac.cli import entry
from dac.cli.checks import validate

SUMMARY = {
    "airspace": ("nmac_paper", "nmac_events_per_fh", "route_len_norm", "alert_frac",
                 "alerts_dropped_frac", "mean_airborne", "wall_s"),
    "stress": ("n_aircraft", "p_nmac", "severity_mean", "v_closing_ratio", "wall_s"),
    "alerts": ("n_intruders", "alert_freq"),
}


def summary_line(cfg, df: pd.DataFrame, path: Path) -> str:
    keys = [k for k in SUMMARY.get(str(cfg.sim.name), ()) if k in df]
    if len(df) == 1:
        parts = [f"{k}={df[k].iloc[0]:.4g}" for k in keys]
    else:
        parts = [f"{k}=[{' '.join(f'{v:.4g}' for v in df[k])}]" for k in keys]
        parts.insert(0, f"rows={len(df)}")
    return f"{cell_name(cfg)}: {' '.join(parts)} -> {path}"


def run_cell(cfg: DictConfig, out_dir: Path, choices: dict, overrides: list[str]) -> dict:
    """Run (or find complete) the cell of `cfg` in `out_dir`; returns its summary:
    {path, skipped, rows, objectives (a `search` job's, else None), <summary values of a
    one-row result>}."""
    validate(cfg)
    path = Path(out_dir) / f"{cfg.sim.name}.parquet"
    keys = results.result_keys(cfg)
    # one job per cell at a time: an identical sweep started alongside waits, then skips
    from filelock import FileLock

    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path.with_name(f".{path.name}.lock"))):
        return _run_cell_locked(cfg, path, keys, choices, overrides)


def _run_cell_locked(cfg, path: Path, keys: dict, choices: dict, overrides: list[str]) -> dict:
    state = results.cell_state(cfg, path, keys)
    if state == "complete" and not cfg.get("force", False):   # force=true: fly it again
        print(f"{cell_name(cfg)}: complete, skipped -> {path}", flush=True)
        return {"path": str(path), "skipped": True,
                "objectives": search.objectives(cfg, pd.read_parquet(path))}
    if state not in ("missing",):
        print(f"[note] {path}: {state}; running the cell again and replacing it",
              file=sys.stderr, flush=True)
    from dac.sim import run_experiment

    df = search.run_seeds(cfg, run_experiment)  # run_experiment(cfg) without `search`
    series = df.attrs.pop("timeseries", None)
    df = results.with_config_columns(df, choices, overrides, keys)
    if "train_seed" in cfg.cas:      # corrected CAS: which network flew, at which weight
        df["train_seed"] = int(cfg.cas.train_seed)
        from dac.correction.policy import flown_w_c

        df["w_c"] = flown_w_c(cfg)   # cas.w_c=training: the network's stored weight
    if series is not None:   # beside the row, written first: a complete row implies it
        series = results.with_config_columns(series, choices, overrides, keys)
        for col in ("train_seed", "w_c"):
            if col in df:
                series[col] = df[col].iloc[0]
        results.write_parquet(series, results.series_path(path), cfg, keys)
    results.write_parquet(df, path, cfg, keys)
    print(summary_line(cfg, df, path), flush=True)
    out = {"path": str(path), "skipped": False, "rows": len(df),
           "objectives": search.objectives(cfg, df)}
    if len(df) == 1:
        out.update({k: float(df[k].iloc[0]) for k in SUMMARY.get(str(cfg.sim.name), ())
                    if k in df})
    return out


def job_threads(threads, multirun: bool, launcher_target: str):
    """`sim.threads` for a job: as given, else (null) one thread for a multirun's job under
    any launcher but the basic one (joblib, Ray, submitit and SLURM run jobs side by side,
    and threads spinning against another job's cost more than they give), else null: every
    core numba has (a single run, or the basic launcher's cells one after another)."""
    if threads is not None or not multirun or launcher_target.endswith("BasicLauncher"):
        return threads
    return 1


def main(cfg: DictConfig) -> dict | tuple[float, ...] | None:
    """Hydra's task function: one cell. Returns the search objectives for a `search` job
    (what the Optuna sweeper reads), else the cell's summary dict."""
    import multiprocessing

    if multiprocessing.parent_process() is not None:   # a launcher's worker process: Ctrl-C
        entry.handle_signals(worker=True)              # during a build is one line there too
    hc = HydraConfig.get()
    threads = job_threads(cfg.sim.get("threads"), hc.mode == RunMode.MULTIRUN,
                          str(hc.launcher.get("_target_", "")))
    if threads != cfg.sim.get("threads"):
        with open_dict(cfg):
            cfg.sim.threads = threads
    out = run_cell(cfg, Path(hc.runtime.output_dir), dict(hc.runtime.choices),
                   list(hc.overrides.task))
    objectives = out.pop("objectives", None)
    return objectives if objectives is not None else out


# what the command prints after Hydra returns (a multirun's `next:` line)
_AFTER: list[str] = []


def cached_result(overrides: list[str]) -> tuple[str, Path] | None:
    """(cell name, path) of a complete result of the single run of `overrides` anywhere
    under paths.outputs (`runs/`, then `multirun/`; the newest first), else None; None
    too under `force=true`."""
    from dac.core.config import compose

    cfg = compose([o for o in overrides if not o.lstrip("+~").startswith("hydra")])
    if cfg.get("force", False):
        return None
    keys = results.result_keys(cfg)
    name = f"{cfg.sim.name}.parquet"
    for root in (Path(cfg.paths.outputs) / "runs", Path(cfg.paths.multirun)):
        if not root.is_dir():
            continue
        for path in sorted(root.rglob(name), key=lambda p: p.stat().st_mtime, reverse=True):
            try:
                stored = results.read_keys(path) or {}
            except Exception:   # noqa: BLE001 - an unreadable file is no cached result
                continue
            if stored.get("result_key") == keys["result_key"] and \
                    results.cell_state(cfg, path, keys) == "complete":
                return cell_name(cfg), path
    return None


def _shown(overrides: list[str]) -> list[str]:
    """A cell's overrides as its folder names them (no paths, no sweep name)."""
    from dac.core.config import is_non_result

    return [o for o in overrides if not is_non_result(o.lstrip("+~").split("=", 1)[0])]


def plan_builds(argv: list[str]) -> tuple[str, list[str]]:
    """(sweep folder, lines): one line per Q table the multirun of the overrides `argv`
    (its command line less the flags) will solve and per
    correction network it will train before its cells fly (its cells not done whose table
    or network is not cached), printed on stderr before the first job starts."""
    from dac.core.artifacts import announce
    from dac.correction.policy import flown_train_cfg, network_is_cached, network_path
    from dac.table.grid import Grid
    from dac.table.vi import table_is_cached, table_path
    from hydra_plugins.dac_sweeper.sweeper import pending_configs

    sweep_dir, pending = pending_configs(argv)
    tables, networks = {}, {}
    for overrides, cfg in pending:
        if results.flies_table(cfg):
            tables.setdefault(table_path(cfg), (cfg, _shown(overrides)))
        if results.flies_network(cfg) and cfg.cas.get("train_if_missing", True):
            train_cfg = flown_train_cfg(cfg)
            networks.setdefault(network_path(train_cfg), (train_cfg, _shown(overrides)))
    lines = []
    for path, (cfg, overrides) in tables.items():
        if not table_is_cached(cfg):
            n = Grid.from_config(cfg.mdp.grid).n_states
            lines.append(announce(
                f"this sweep solves the Q table mdp={cfg.mdp.name} ({n:,} states) before "
                "the cells that fly it", f"not cached under key {path.stem} (first such cell: "
                f"{' '.join(overrides)})", path, "solve", n, prefix="plan"))
    for path, (cfg, overrides) in networks.items():
        if not network_is_cached(cfg):
            steps = int(cfg.correction.dqn.total_steps)
            lines.append(announce(
                f"this sweep trains the correction network correction={cfg.correction.name} "
                f"seed={cfg.seed} ({steps:,} steps) before the cells that fly it",
                f"not cached under key {path.stem} (first such cell: {' '.join(overrides)})",
                path, "train", steps, prefix="plan"))
    return sweep_dir, lines


def _prepare(argv: list[str]) -> list[str]:
    """The validated command line made ready for Hydra: `--force` as `force=true`; a
    multirun named (`sweep_id`, from its overrides unless given), its done cells skipped in
    this process before any job starts for them (`hydra/sweeper=skip_done`), and the tables
    and networks it will build said first; a single run whose result is already complete
    ends here, naming it."""
    from hydra_plugins.dac_sweeper.sweeper import with_default_sweep_id, with_skip_done

    argv = ["force=true" if a == "--force" else a for a in argv]
    flags, overrides = entry.split_argv(argv)
    if {"--hydra-help", "--cfg", "-c", "--info", "-i", "--shell-completion", "-sc"} & \
            set(flags):
        return argv
    if not {"-m", "--multirun"} & set(flags):
        found = cached_result(overrides)
        if found is not None:
            print(f"{found[0]}: complete, not flown again -> {found[1]} (--force or "
                  "force=true flies it again)", flush=True)
            raise SystemExit(0)
        return argv
    argv = with_skip_done(with_default_sweep_id(argv))
    if "hydra/sweeper=skip_done" in argv:
        sweep_dir, _ = plan_builds(entry.split_argv(argv)[1])
        _AFTER.append(f"next: python -m dac.report --results {sweep_dir}")
    return argv


_command = entry.command(main, __doc__, "python -m dac.run", prepare=_prepare)


def cli(argv: list[str] | None = None):
    """The console script `dac-run`: the command, then (a multirun) where its report is."""
    _AFTER.clear()
    out = _command(argv)
    for line in _AFTER:
        print(line, flush=True)
    return out


if __name__ == "__main__":
    cli()
