"""Shared fixtures: configs composed into a temporary outputs folder, a solved small table."""

from __future__ import annotations

import pytest

from dac.core.config import compose


@pytest.fixture(scope="session")
def small_outputs(tmp_path_factory):
    """One outputs folder for the whole session, so the small table is solved once."""
    return tmp_path_factory.mktemp("outputs")


@pytest.fixture(scope="session")
def small_cfg(small_outputs):
    return compose(["mdp=small", f"paths.outputs={small_outputs}"])


@pytest.fixture(scope="session")
def small_table(small_cfg):
    from dac.table.vi import table_from_config

    return table_from_config(small_cfg, progress=False)


MAIN_IS_THE_COMMAND = ("dac.report", "dac.publish", "dac.reproduce")


class Ran:
    """What a command run in process left: its exit code and what it printed."""

    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def _end_reused_workers() -> None:
    """Shut joblib's reusable loky workers down: a later command's workers must start anew,
    with its environment (DAC_OUTPUTS) and its output, as a fresh command's do."""
    import sys

    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    if loky is not None and loky._executor is not None:
        loky._executor.shutdown(wait=True, kill_workers=True)
        loky._executor = None


def run_command(module, args, outputs=None, cwd=None, **env) -> Ran:
    """Run a command (`module.cli(args)`, or `main(args)` for report, publish and reproduce)
    in this process, as `python -m module args` with `DAC_OUTPUTS=outputs` would, and return
    its exit code, stdout and stderr (like `subprocess.run`). It skips what only a fresh
    process adds: the start-up (imports, compiled kernels) and the SIGINT/SIGTERM handlers
    (kept out of pytest; each command keeps a subprocess test of those). Hydra's logging
    handlers are taken down afterwards, so no later test writes to a closed buffer."""
    import contextlib
    import importlib
    import logging
    import os
    import sys
    import tempfile

    from dac.cli import entry

    mod = importlib.import_module(module)
    loggers = [(lg, list(lg.handlers), lg.level)
               for lg in (logging.getLogger(), logging.getLogger("hydra"))]
    code = 0
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(entry, "handle_signals", lambda worker=False: None)
        mp.setattr(sys, "argv", [module])
        if outputs is not None:
            mp.setenv("DAC_OUTPUTS", str(outputs))
        for key, value in env.items():
            mp.setenv(key, str(value))
        if cwd is not None:
            mp.chdir(cwd)
        # file descriptors 1 and 2 too: what a launcher's worker processes print is the
        # command's output as well
        out, err = (tempfile.TemporaryFile("w+", buffering=1) for _ in range(2))
        saved = []
        try:
            sys.stdout.flush()
            sys.stderr.flush()
            saved = [os.dup(1), os.dup(2)]
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                rc = (mod.main if module in MAIN_IS_THE_COMMAND else mod.cli)(list(args))
            code = rc if isinstance(rc, int) and not isinstance(rc, bool) else 0
        except SystemExit as ended:
            code = ended.code if isinstance(ended.code, int) else int(ended.code is not None)
        finally:
            _end_reused_workers()
            out.flush()
            err.flush()
            for fd, copy in zip((1, 2), saved, strict=False):
                os.dup2(copy, fd)
                os.close(copy)
            for logger, handlers, level in loggers:
                for handler in list(logger.handlers):
                    if handler not in handlers:
                        logger.removeHandler(handler)
                        handler.close()
                for handler in handlers:
                    if handler not in logger.handlers:
                        logger.addHandler(handler)
                logger.setLevel(level)
    texts = []
    for f in (out, err):
        f.seek(0)
        texts.append(f.read())
        f.close()
    return Ran(code, *texts)


@pytest.fixture
def in_process():
    """`in_process(module, args, outputs)`: `run_command`, as a fixture."""
    return run_command
