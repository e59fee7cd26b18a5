"""Train the deep correction: `python -m dac.train correction=closest` (or sector).

    python -m dac.train experiment=correction_smoke

Thin Hydra entry: the config is validated first (a bad value such as
`correction.dqn.total_steps=-5`: one line naming the key and its allowed range, exit code 2,
before the table is loaded), then `dac.correction.policy.load_or_train` returns the cached
network artifact or trains it (progress bar only on a terminal; scalars to
`<artifact>.log.csv`).
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from dac import entry
from dac.config import CONF_DIR, ConfigError


def run(cfg: DictConfig, progress: bool | None = None) -> dict:
    """Train (or find) the correction network of `cfg`; returns where it and its log are."""
    from dac.correction.policy import load_or_train, log_path_of

    if progress is None:
        progress = sys.stderr.isatty()
    _, path, cached = load_or_train(cfg, progress=progress)
    return {"network": str(path), "log": str(log_path_of(path)), "cached": cached}


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    try:
        out = run(cfg)
    except ConfigError as err:
        entry.fail(str(err))
    except OSError as err:
        entry.fail_on_os_error(err)
    state = "found cached" if out["cached"] else "trained"
    print(f"{state} correction network: {out['network']}\ntraining log: {out['log']}")
    return out


def cli() -> None:
    sys.argv[1:] = entry.guard(sys.argv[1:], __doc__, "python -m dac.train")
    entry.handle_signals()
    main()


if __name__ == "__main__":
    cli()
