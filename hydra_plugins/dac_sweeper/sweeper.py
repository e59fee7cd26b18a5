"""Hydra's basic sweeper, less the cells already done (the default sweeper of `dac.run -m`).

Before each batch goes to the launcher, the launching process composes every cell, finds its
job folder (`hydra.sweep.dir/subdir`) and skips the cell when its parquet is complete with
the same result key (`dac.analysis.results.cell_state`, the check a job makes itself): no job starts
for it, so rerunning a finished sweep only reads file metadata. The rest run as under
`hydra/sweeper=basic`.
"""

import copy
from dataclasses import dataclass
from pathlib import Path

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf, open_dict

from dac.core.config import memoize_config_files


@dataclass
class SkipDoneSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.dac_sweeper.sweeper.SkipDoneSweeper"


ConfigStore.instance().store(group="hydra/sweeper", name="skip_done",
                             node=SkipDoneSweeperConf, provider="dac")

# Hydra's plugin scan imports this module in every dac process that runs Hydra: from here on
# each config file's YAML is parsed once per process (the launch-side check and
# `all_cells_done` compose every cell of a sweep)
memoize_config_files()


def cell_done(sweep_config, quiet: bool = False) -> bool:
    """Whether the cell of `sweep_config` (a composed job config, `hydra` node included) has
    a complete parquet of its result key in its job folder; prints the skip line if so."""
    from dac.analysis.results import cell_name, cell_state, result_keys

    hydra = sweep_config.hydra
    task = OmegaConf.masked_copy(sweep_config, [k for k in sweep_config if k != "hydra"])
    if "sim" not in task or "name" not in task.sim or task.get("force", False):
        return False   # force=true (`--force`): every cell flies again
    path = Path(str(hydra.sweep.dir)) / str(hydra.sweep.subdir) / f"{task.sim.name}.parquet"
    if not path.exists() or cell_state(task, path, result_keys(task)) != "complete":
        return False
    if not quiet:
        print(f"{cell_name(task)}: complete, skipped -> {path}", flush=True)
    return True


def _sweep_configs(loader, config, cells):
    """Yield each cell's job config (`hydra` node included), as `loader.load_sweep_config`
    would compose it. Hydra composes each distinct set of group choices once; a cell's value
    overrides are then applied to a copy with Hydra's own `_apply_overrides_to_config`, and
    its `hydra.overrides.task` and `hydra.job.override_dirname` set as Hydra sets them, so a
    sweep over seeds, rates and knobs composes once per CAS (tests/test_sweeper_compose.py
    checks the two agree). A cell the shortcut cannot take is composed in full."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl, get_overrides_dirname
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from dac.core.config import is_group_choice

    parser = OverridesParser.create()
    refs: dict[tuple, object] = {}
    for overrides in cells:
        overrides = list(overrides)
        choices = tuple(o for o in overrides if is_group_choice(o))
        try:
            parsed = parser.parse_overrides(overrides)
            if any(o.is_hydra_override() for o in parsed):
                raise ValueError("a hydra override in a cell")
            if choices not in refs:
                refs[choices] = loader.load_sweep_config(config, list(choices))
            cfg = copy.deepcopy(refs[choices])
            values = [o for o in parsed if not is_group_choice(o.input_line)]
            ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
            # as Hydra records them: each value in its one spelling (canonical_override)
            cfg.hydra.overrides.task = [o.input_line for o in parsed]
            dirname = cfg.hydra.job.config.override_dirname
            cfg.hydra.job.override_dirname = get_overrides_dirname(
                overrides=parsed, kv_sep=dirname.kv_sep, item_sep=dirname.item_sep,
                exclude_keys=dirname.exclude_keys)
            OmegaConf.copy_cache(from_config=config, to_config=cfg)
        except Exception:  # noqa: BLE001 - composed in full, as the job will be
            cfg = loader.load_sweep_config(config, overrides)
        yield overrides, cfg


def _cells_state(loader, config, cells, initial_job_idx: int = 0, quiet: bool = False):
    """Yield (overrides, job config, done) per cell of a batch, each composed as the job
    would be (`_sweep_configs`) and checked as the launcher checks it (`cell_done`); the
    job's HydraConfig is set while the caller holds its cell."""
    from hydra.core.hydra_config import HydraConfig

    saved = HydraConfig.instance().cfg
    try:
        for idx, (overrides, cfg) in enumerate(_sweep_configs(loader, config, cells)):
            with open_dict(cfg):
                cfg.hydra.job.id = f"check_{initial_job_idx + idx}"
                cfg.hydra.job.num = initial_job_idx + idx
            HydraConfig.instance().set_config(cfg)
            yield overrides, cfg, cell_done(cfg, quiet)
    finally:
        HydraConfig.instance().cfg = saved


def _pending(loader, config, cells, initial_job_idx: int = 0, quiet: bool = False,
             first_only: bool = False) -> list:
    """The cells (override lists) of a batch whose job folder holds no complete result,
    each composed as the job would be (`_sweep_configs`, `cell_done`); with `first_only`,
    up to the first."""
    pending = []
    for overrides, _, done in _cells_state(loader, config, cells, initial_job_idx, quiet):
        if not done:
            pending.append(overrides)
            if first_only:
                break
    return pending


def pending_configs(argv: list[str]) -> tuple[str, list]:
    """(the sweep's folder, [(overrides, resolved task config)] of its cells not done) of
    the `dac.run --multirun` command line `argv`, as its launching process finds them: what
    `dac.run` reads to say, before the first job starts, which tables and networks the
    sweep will build."""
    loader, config, cells = sweep_cells(argv)
    pending = []
    for overrides, cfg, done in _cells_state(loader, config, cells, quiet=True):
        if not done:
            task = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
            pending.append((overrides, OmegaConf.create(OmegaConf.to_container(task,
                                                                               resolve=True))))
    return str(config.hydra.sweep.dir), pending


def default_sweep_id(overrides: list[str]) -> str:
    """The sweep name of a multirun given none: `sweep-<hash>` of its sorted overrides less
    the non-result keys (launcher, jobs, paths, `force`), so the same sweep typed again, in
    any order, resumes in the same folder."""
    from dac.core.artifacts import config_hash
    from dac.core.config import is_non_result

    kept = sorted(o for o in overrides
                  if not is_non_result(o.lstrip("+~").split("=", 1)[0]))
    return "sweep-" + config_hash(kept, 12)


def with_default_sweep_id(argv: list[str]) -> list[str]:
    """`argv` (a validated `dac.run --multirun` command line) with `sweep_id=<default_sweep_id>`
    added where neither the command line nor its experiment names the sweep (nor
    `hydra.sweep.dir` places it): conf/config.yaml's default, a timestamp, would start a new
    folder each time."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dac.cli.entry import split_argv
    from dac.core.config import CONF_DIR

    flags, overrides = split_argv(argv)
    keys = [o.lstrip("+~").split("=", 1)[0] for o in overrides]
    if not {"-m", "--multirun"} & set(flags) or {"sweep_id", "hydra.sweep.dir"} & set(keys):
        return argv
    experiment = [o for o in overrides if o.lstrip("+~").split("=", 1)[0] == "experiment"]
    if any("," in o for o in experiment):
        return argv   # a sweep over experiments: each may name its own sweep
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=experiment)
    GlobalHydra.instance().clear()
    if not str(OmegaConf.to_container(cfg, resolve=False).get("sweep_id", "")).startswith(
            "${now:"):
        return argv   # the experiment names its sweep
    return [*argv, f"sweep_id={default_sweep_id(overrides)}"]


def sweep_cells(argv: list[str]):
    """(loader, master config, cells) of the `dac.run --multirun` command line `argv` (its
    overrides), as that command's launching process finds them: the same master config, the
    same sweep expansion."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode

    from dac.core.config import CONF_DIR

    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF_DIR)))
    config = loader.load_configuration("config", overrides=list(argv),
                                       run_mode=RunMode.MULTIRUN)
    task = [o for o in argv if not o.lstrip("+~").startswith("hydra")]
    params = [f"{k}={v}" for k, v in (config.hydra.sweeper.get("params") or {}).items()]
    parsed = OverridesParser.create().parse_overrides(params + task)
    cells = [c for batch in BasicSweeper.split_arguments(parsed, None) for c in batch]
    return loader, config, cells


def all_cells_done(argv: list[str]) -> int:
    """How many cells the `dac.run --multirun` command line `argv` (its overrides) has if
    every one is done, found as that command's launching process would find them (the same
    sweep expansion, the same `cell_done`), else 0 (it stops at the first cell not done):
    `dac.study` does not start a command whose cells are all done. 0 as well where the
    command would not use Hydra's basic sweeper (as `with_skip_done` decides)."""
    loader, config, cells = sweep_cells(argv)
    if config.hydra.runtime.choices.get("hydra/sweeper") not in ("basic", "skip_done"):
        return 0
    return 0 if _pending(loader, config, cells, quiet=True, first_only=True) else len(cells)


class SkipDoneSweeper(BasicSweeper):
    """BasicSweeper whose launcher gets only the cells not done yet.

    A batch left with one cell under the local joblib launcher runs it in the launching
    process (Hydra's basic launcher): one job cannot use a second core, and starting a worker
    process (imports, kernels) costs about 3 s here, more than most single cells.
    """

    def setup(self, *, hydra_context, task_function, config) -> None:
        super().setup(hydra_context=hydra_context, task_function=task_function, config=config)
        inner = self.launcher
        loader = hydra_context.config_loader

        def in_process():
            from hydra._internal.core_plugins.basic_launcher import BasicLauncher

            basic = BasicLauncher()
            basic.setup(hydra_context=hydra_context, task_function=task_function,
                        config=config)
            return basic

        class _Pending:
            """The configured launcher, handed only the batch's cells not done yet."""

            def launch(self, job_overrides, initial_job_idx):
                pending = _pending(loader, config, job_overrides, initial_job_idx)
                if not pending:
                    return []
                if len(pending) == 1 and type(inner).__name__ == "JoblibLauncher":
                    return in_process().launch(pending, initial_job_idx)
                return inner.launch(pending, initial_job_idx)

        self.launcher = _Pending()


def with_skip_done(argv: list[str]) -> list[str]:
    """`argv` (a validated `dac.run` command line) with `hydra/sweeper=skip_done` added when
    it is a multirun that would use Hydra's basic sweeper: no sweeper on the command line and
    none picked by its `experiment` (an Optuna search keeps its own sweeper)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dac.cli.entry import split_argv
    from dac.core.config import CONF_DIR

    flags, overrides = split_argv(argv)
    if not {"-m", "--multirun"} & set(flags) or \
            any(o.lstrip("+~").startswith("hydra/sweeper") for o in overrides):
        return argv
    experiment = [o for o in overrides if o.lstrip("+~").split("=", 1)[0] == "experiment"]
    if any("," in o for o in experiment):
        return argv  # a sweep over experiments: leave the sweeper as it is
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=experiment, return_hydra_config=True)
    GlobalHydra.instance().clear()
    if cfg.hydra.runtime.choices.get("hydra/sweeper") != "basic":
        return argv
    return [*argv, "hydra/sweeper=skip_done"]
