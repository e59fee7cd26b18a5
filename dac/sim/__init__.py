"""Simulators: airspace, stress test, alert frequency, policy slices, trajectories.

`run_experiment(cfg)` validates the config, builds the CAS and runs the experiment named by
`cfg.sim.name`, returning its rows as a DataFrame (what `python -m dac.run` writes).
"""

from __future__ import annotations

import importlib

import pandas as pd

from dac.core.config import ConfigError, check_values

EXPERIMENTS = ("airspace", "stress", "alerts", "slices", "trajectories")


def experiment_module(name: str):
    if name not in EXPERIMENTS:
        raise ConfigError(f"sim.name={name!r}: unknown experiment; valid: {', '.join(EXPERIMENTS)}")
    return importlib.import_module(f"dac.sim.{name}")


def validate(cfg) -> None:
    """Check every input of the experiment (the rule table's ranges, the CAS factory, the
    experiment's cross-key checks) before anything runs."""
    from dac.cas.base import check_cas

    check_values(cfg)
    check_cas(cfg)
    experiment_module(str(cfg.sim.name)).validate(cfg)


def run_experiment(cfg, cas=None) -> pd.DataFrame:
    """Rows of one experiment cell; `cas` overrides the one built from `cfg.cas`."""
    from dac.cas.base import make_cas

    validate(cfg)
    module = experiment_module(str(cfg.sim.name))
    return module.run(cfg, cas if cas is not None else make_cas(cfg))
