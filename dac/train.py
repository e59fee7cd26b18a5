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

from omegaconf import DictConfig

from dac.cli import entry


def run(cfg: DictConfig, progress: bool | None = None) -> dict:
    """Train (or find) the correction network of `cfg`; returns where it and its log are."""
    from dac.correction.policy import load_or_train, log_path_of

    if progress is None:
        progress = sys.stderr.isatty()
    _, path, cached = load_or_train(cfg, progress=progress)
    return {"network": str(path), "log": str(log_path_of(path)), "cached": cached}


def main(cfg: DictConfig) -> dict:
    """Hydra's task function."""
    out = run(cfg)
    state = "found cached" if out["cached"] else "trained"
    print(f"{state} correction network: {out['network']}\ntraining log: {out['log']}")
    return out


cli = entry.command(main, __doc__, "python -m dac.train")


if __name__ == "__main__":
    cli()
