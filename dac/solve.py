"""`python -m dac.solve [overrides]`: build or load the pairwise Q table of the chosen mdp.

Prints, as its last stdout line, one JSON object: states, nnz, sweeps, residual, build_s,
solve_s, cached, path.
"""

from __future__ import annotations

import json
import sys

import hydra
from omegaconf import DictConfig

from dac.config import CONF_DIR, ConfigError, check_group_choices
from dac.vi import table_from_config


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    table = table_from_config(cfg)
    keys = ("states", "nnz", "sweeps", "residual", "build_s", "solve_s", "sweep_s", "cached",
            "path")
    print(json.dumps({k: table.meta.get(k) for k in keys}))


if __name__ == "__main__":
    try:
        check_group_choices(sys.argv[1:])
        main()
    except ConfigError as err:
        sys.exit(f"error: {err}")
