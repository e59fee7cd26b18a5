"""Hydra's Optuna sweeper with three additions for `dac` searches (`experiment=reward_search`):

- the sweep folder exists before the study opens, so an sqlite storage inside it works;
- a new study's trial 0 is the config's own values of the searched keys (e.g. the paper's
  reward weights; `search.start_at_config`), so the search is measured against them under
  the same seeds and settings;
- a continued study's sampler is seeded with `seed + trials so far`, so the rerun does not
  draw the first run's parameters again (and the same history gives the same trials);
- after the sweep (also after a failed one), the study's trial table is written beside it as
  `<sweep dir>/trials.parquet` (`dac.analysis.search.write_trial_table`).

Selected by `hydra.sweeper._target_` (the preset sets it). Needs the `search` extra
(`hydra-optuna-sweeper`); without it this module defines nothing, so Hydra's plugin scan
stays quiet.
"""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import OmegaConf

try:
    from hydra_plugins.hydra_optuna_sweeper.optuna_sweeper import OptunaSweeper
except ImportError:  # the optional `search` extra is not installed
    OptunaSweeper = None

log = logging.getLogger(__name__)


def _task_config(config):
    """The job-level config (the `hydra` node dropped), as the jobs see it."""
    return OmegaConf.masked_copy(config, [k for k in config if k != "hydra"])


def _check_same_experiment(study, config: dict, sweep_dir) -> None:
    """A study continues only with the config its trials ran under (the searched keys
    aside); another experiment under the same sweep_id is refused with one line."""
    from dac.analysis import search
    from dac.cli import entry

    stored = study.user_attrs.get("dac_config")
    if stored is None:      # a new study (or one from before the check): record it
        study.set_user_attr("dac_config", config)
        return
    differ = search.study_mismatch(stored, config)
    if differ:
        shown = ", ".join(differ[:5]) + (f" (+{len(differ) - 5} more)" if len(differ) > 5 else "")
        entry.fail(f"the search study {study.study_name} in {sweep_dir} ran with other values "
                   f"of {shown}; give this search its own sweep_id=... (or delete that folder)")


def _fail_interrupted(study) -> None:
    """Trials left RUNNING by an interrupted sweep are marked FAIL (they never finish)."""
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study._storage.set_trial_state(t._trial_id, TrialState.FAIL)
        log.info(f"Trial {t.number} was interrupted (RUNNING): marked FAIL")


if OptunaSweeper is not None:
    class TrialTableOptunaSweeper(OptunaSweeper):
        """Hydra's Optuna sweeper; writes `trials.parquet` beside the sweep."""

        def sweep(self, arguments: list[str]) -> None:
            # optuna is imported here, not at module level: Hydra's plugin scan imports this
            # module in every job, and optuna's import alone takes about a second
            import optuna
            from hydra.utils import instantiate
            from hydra_plugins.hydra_optuna_sweeper._impl import create_params_from_overrides

            from dac.analysis import search

            impl = self.sweeper
            config = impl.config
            task_cfg = _task_config(config)
            search.check(task_cfg)
            objectives = search.objective_names(task_cfg)
            directions = impl._get_directions()
            if len(directions) != len(objectives):
                raise ValueError(
                    f"hydra.sweeper.direction={directions}: one direction per "
                    f"search.objectives entry {objectives} is needed")
            sweep_dir = Path(str(config.hydra.sweep.dir))
            sweep_dir.mkdir(parents=True, exist_ok=True)
            params = [f"{k!s}={v}" for k, v in (impl.params or {}).items()] + list(arguments)
            distributions, _ = create_params_from_overrides(params)
            searched = sorted(distributions)
            study = optuna.create_study(study_name=impl.study_name, storage=impl.storage,
                                        directions=directions, load_if_exists=True)
            _check_same_experiment(study, search.study_config(task_cfg, searched), sweep_dir)
            _fail_interrupted(study)
            settings = search.settings(task_cfg)
            if impl.storage is not None and not study.trials and settings.get(
                    "start_at_config", False):
                start = {k: OmegaConf.select(task_cfg, k) for k in searched}
                inside = {k: v for k, v in start.items()
                          if v is not None and distributions[k]._contains(
                              distributions[k].to_internal_repr(v))}
                if inside:
                    study.enqueue_trial(inside)
                    log.info(f"Trial 0: the config's values {inside}")
            sampler_cfg = config.hydra.sweeper.get("sampler")
            if study.trials and sampler_cfg is not None and sampler_cfg.get("seed") is not None:
                seed = int(sampler_cfg.seed) + len(study.trials)
                impl.sampler = instantiate(sampler_cfg, seed=seed)
                log.info(f"Continuing the study ({len(study.trials)} trials): sampler seed {seed}")
            try:
                impl.sweep(arguments)
            finally:
                path = sweep_dir / search.TRIALS_FILE
                try:
                    study = optuna.load_study(study_name=impl.study_name, storage=impl.storage)
                    df = search.write_trial_table(study, objectives, directions, task_cfg,
                                                  searched, path)
                    log.info(f"Trial table ({len(df)} trials) -> {path}")
                except Exception as err:  # never hide the sweep's own error
                    log.warning(f"trial table not written ({path}): {err}")
