"""`python -m dac.solve [overrides]`: build or load the pairwise Q table of the chosen mdp.

    python -m dac.solve mdp=small

The config is validated first (a bad value: one line naming the key and its allowed range,
exit code 2). Progress bars only when stderr is a terminal. Prints, as its last stdout line,
one JSON object: states, nnz, sweeps, residual, build_s, solve_s, sweep_s, cached, path.
"""

from __future__ import annotations

import json
import sys

from omegaconf import DictConfig

from dac.cli import entry


def run(cfg: DictConfig, progress: bool | None = None) -> dict:
    """Solve (or find) the table of `cfg.mdp`; returns its summary dict."""
    from dac.table.vi import table_from_config

    if progress is None:
        progress = sys.stderr.isatty()
    table = table_from_config(cfg, progress=progress)
    keys = ("states", "nnz", "sweeps", "residual", "build_s", "solve_s", "sweep_s", "cached",
            "path")
    return {k: table.meta.get(k) for k in keys}


def main(cfg: DictConfig) -> dict:
    """Hydra's task function."""
    out = run(cfg)
    print(json.dumps(out))
    return out


cli = entry.command(main, __doc__, "python -m dac.solve")


if __name__ == "__main__":
    cli()
