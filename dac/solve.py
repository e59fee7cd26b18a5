"""`python -m dac.solve [overrides]`: build or load the pairwise Q table of the chosen mdp.

    python -m dac.solve mdp=small

The config is validated first (a bad value: one line naming the key and its allowed range,
exit code 2). Progress bars only when stderr is a terminal. Prints, as its last stdout line,
one JSON object: states, nnz, sweeps, residual, build_s, solve_s, sweep_s, cached, path.
A single solve's folder is `<paths.outputs>/runs/<date>/<time>_solve_<mdp>_<pid>-<token>`.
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


# a single solve's folder (its solve.log, .hydra): named after the solve, not after the
# airspace cell of conf/config.yaml's hydra.run.dir
RUN_DIR = ("hydra.run.dir=${paths.outputs}/runs/${now:%Y-%m-%d}/"
           "${now:%H-%M-%S}_solve_${mdp.name}_${dac.unique:}")


def _own_run_dir(argv: list[str]) -> list[str]:
    if any(a.lstrip("+").startswith("hydra.run.dir=") for a in argv):
        return argv
    return [*argv, RUN_DIR]


cli = entry.command(main, __doc__, "python -m dac.solve", prepare=_own_run_dir)


if __name__ == "__main__":
    cli()
