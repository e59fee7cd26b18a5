"""Train the deep correction: `python -m dac.train correction=closest` (or sector).

Thin Hydra entry: compose, then `dac.correction.policy.load_or_train`, which returns the
cached network artifact or trains it (tqdm progress; scalars to `<artifact>.log.csv`).
Smoke run: `python -m dac.train experiment=correction_smoke`.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig


def run(cfg: DictConfig, progress: bool = True) -> dict:
    """Train (or find) the correction network of `cfg`; returns where it and its log are."""
    from dac.correction.policy import load_or_train, log_path_of

    _, path, cached = load_or_train(cfg, progress=progress)
    return {"network": str(path), "log": str(log_path_of(path)), "cached": cached}


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    out = run(cfg)
    state = "found cached" if out["cached"] else "trained"
    print(f"{state} correction network: {out['network']}\ntraining log: {out['log']}")


if __name__ == "__main__":
    main()
