"""The one way into every command (`dac.run`, `dac.solve`, `dac.train`, `dac.study`).

`guard(argv, doc)` runs before Hydra starts any job: it expands `cas=all`, enumerates EVERY
cell of a multirun (comma lists, `range()`, `choice()`, `glob()`), composes each one and
validates the whole composed config (`dac.cli.checks.validate`: types and ranges of every number,
the grid, the model, the reward, the simulator, the correction, the CAS, the airborne-count
memory guard). A bad value ends the command with one line on stderr naming the key and the
allowed range, exit code 2, no traceback. `--help` prints the command's own help.

`handle_signals()` makes SIGINT/SIGTERM end the command's child processes (joblib's loky
workers, a study's stage commands) before it exits, so nothing keeps running or writing.

`command(task, doc, prog)` makes a command's console script from its task: guard, signals,
then Hydra (`task(cfg)` per job) or, for the study, `task(argv)`; a ConfigError raised by the
task ends the command as a bad value does (one line, exit code 2).
"""

from __future__ import annotations

import functools
import os
import signal
import sys
from collections.abc import Callable

import hydra

from dac.cli.checks import check_jobs
from dac.core.artifacts import building_now, remove_partial_writes
from dac.core.config import CONF_DIR, ConfigError, cells, group_options, in_all_options

EXIT_BAD_INPUT = 2
# config groups (conf/<group>/) that `+group=option` may add
GROUPS = ("cas", "correction", "experiment", "mdp", "sim")
# overrides that configure Hydra or the launcher, not the result (not composed into cells)
_HYDRA_FLAGS_WITH_VALUE = ("--config-name", "-cn", "--config-path", "-cp", "--config-dir",
                           "-cd", "--experimental-rerun", "--info", "-i")


def fail(message: str, code: int = EXIT_BAD_INPUT):
    """Print `error: message` (one line) on stderr and exit with `code`."""
    print(f"error: {message}", file=sys.stderr, flush=True)
    raise SystemExit(code)


# nested config groups also reachable with a dot, as their keys are (`sim.surveillance=adsb`
# is `sim/surveillance=adsb`, `correction.env=airspace` is `correction/env=airspace`;
# `sim.surveillance.pos_sigma_m=5` stays a key override)
GROUP_ALIASES = {"sim.surveillance": "sim/surveillance", "correction.env": "correction/env"}


def expand_all(argv: list[str]) -> list[str]:
    """Replace `cas=all` by the comma list of every CAS option (multirun turned on), and a
    dotted nested group (`GROUP_ALIASES`) by its group override."""
    out = []
    expanded = False
    for arg in argv:
        if arg == "cas=all":
            arg = "cas=" + ",".join(in_all_options("cas"))
            expanded = True
        key, eq, value = arg.partition("=")
        if eq and key in GROUP_ALIASES:
            arg = f"{GROUP_ALIASES[key]}={value}"
        out.append(arg)
    if expanded and not ({"-m", "--multirun"} & set(out)):
        out.insert(0, "--multirun")
    return out


def split_argv(argv: list[str]) -> tuple[list[str], list[str]]:
    """(flags, overrides) of a Hydra command line."""
    flags, overrides = [], []
    it = iter(argv)
    for arg in it:
        if arg in _HYDRA_FLAGS_WITH_VALUE:
            flags += [arg, next(it, "")]
        elif arg.startswith("-"):
            flags.append(arg)
        else:
            overrides.append(arg)
    return flags, overrides


def guard(argv: list[str], doc: str = "", prog: str = "") -> list[str]:
    """Validate the command line `argv` (every cell of a multirun) before anything runs;
    returns the argv to hand to Hydra (with `cas=all` expanded). Exits 2 on a bad value."""
    argv = expand_all(list(argv))
    if {"--help", "-h"} & set(argv) and doc:
        print(doc.strip())
        print("\nConfig groups (group=option): " + "; ".join(
            f"{g}: {', '.join(group_options(g))}" for g in ("cas", "correction", "experiment",
                                                         "mdp", "sim")))
        hydra_help = f"; `{prog} --hydra-help` for Hydra's own flags" \
            if "dac.study" not in prog else ""
        print(f"\nConfig overrides are Hydra's (key=value){hydra_help}. Every value is "
              "validated before anything runs.")
        raise SystemExit(0)
    flags, overrides = split_argv(argv)
    if {"--hydra-help", "--cfg", "-c", "--info", "-i", "--shell-completion", "-sc"} & set(flags):
        return argv
    multirun = bool({"-m", "--multirun"} & set(flags))
    check_added_keys(overrides)
    # Hydra's own settings (launcher, run dir) are not part of a job's config
    try:
        jobs = cells([o for o in overrides if not o.lstrip("+~").startswith("hydra")],
                     multirun)
    except ConfigError as err:
        fail(str(err))
    check_cells(jobs)
    check_writable(jobs[0] if jobs else [], multirun)
    return argv


def writable_problem(folder) -> str | None:
    """Why `folder` cannot be written, else None: a probe file in it, or (missing) a probe
    folder in its nearest existing parent; nothing is left behind."""
    import tempfile
    from pathlib import Path

    folder = Path(folder)
    base = folder
    while not base.exists() and base != base.parent:
        base = base.parent
    try:
        if not base.is_dir():
            return f"{base} is not a folder"
        if base == folder:
            with tempfile.NamedTemporaryFile(dir=folder, prefix=".dac-probe-"):
                pass
        else:
            tempfile.TemporaryDirectory(dir=base, prefix=".dac-probe-").cleanup()
    except OSError as err:
        return err.strerror or str(err)
    return None


def check_writable(job: list[str], multirun: bool) -> None:
    """Exit 2 with one line naming the folder when the outputs (artifacts, multirun) of `job`
    cannot be written: missing under a read-only tree, read-only, or full."""
    from dac.core.config import compose

    paths = compose(job).paths
    for key in ("outputs", "artifacts") + (("multirun",) if multirun else ()):
        problem = writable_problem(paths[key])
        if problem:
            fail(f"cannot write paths.{key} = {paths[key]}: {problem} (set DAC_OUTPUTS or "
                 "paths.outputs= to a writable folder)")


def fail_on_os_error(err: OSError):
    """One line for a write that failed mid-run (a full disk, a folder made read-only)."""
    where = f"{err.filename}: " if getattr(err, "filename", None) else ""
    fail(f"could not write {where}{err.strerror or err} (finished cells are kept; free space "
         "or fix the folder, then rerun to resume)")


def check_added_keys(overrides: list[str]) -> None:
    """Exit 2 on `+key=value` adding a top-level key the config does not have (a typo would
    otherwise be carried along silently); config groups and Hydra's keys may be added."""
    from dac.core.config import compose

    added = [o for o in overrides if o.startswith("+") and not o.startswith("++")]
    names = {o.lstrip("+").split("=", 1)[0] for o in added}
    unknown = sorted(n for n in names if "." not in n and "/" not in n and n != "hydra")
    if not unknown:
        return
    root = compose([])
    valid = sorted(set(root) | set(GROUPS))
    for name in unknown:
        if name not in valid:
            fail(f"+{name}: unknown top-level key; valid: {', '.join(valid)}")


def check_cells(jobs: list[list[str]]) -> None:
    """Compose and validate every job's config; exit 2 naming the job and the key."""
    try:
        check_jobs(jobs)
    except ConfigError as err:
        fail(str(err))


# ---------------------------------------------------------------- shutdown ---------------

def _children():
    import psutil

    try:
        return psutil.Process().children(recursive=True)
    except psutil.Error:
        return []


def end_children(timeout: float = 10.0) -> None:
    """Terminate every descendant process (SIGTERM, then SIGKILL after `timeout` s)."""
    import psutil

    procs = _children()
    for p in procs:
        try:
            p.terminate()
        except psutil.Error:
            pass
    _, alive = psutil.wait_procs(procs, timeout=timeout)
    for p in alive:
        try:
            p.kill()
        except psutil.Error:
            pass


def handle_signals(worker: bool = False) -> None:
    """On SIGINT/SIGTERM: one line (what was being built and what is kept, else that the
    finished cells are kept), end the child processes, delete the temporary files of the
    writes under way, exit 128 + signal number (no traceback). A launcher's `worker` says
    its line only when it was building something (the launching process says the rest)."""

    def handler(signum, _frame):
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        stopped = building_now()
        if stopped:
            print(f"\n{signal.Signals(signum).name}: stopped {stopped}", file=sys.stderr,
                  flush=True)
        elif not worker:
            print(f"\n{signal.Signals(signum).name}: stopping (children ended; finished "
                  "cells are kept, a rerun resumes)", file=sys.stderr, flush=True)
        end_children()
        remove_partial_writes()
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


# ---------------------------------------------------------------- failed runs ------------
# what Hydra writes into a single run's folder before the task starts (the job's config
# under `.hydra/` and its log file), and the cell's lock file of `dac.run`
_HYDRA_FILES = ("config.yaml", "hydra.yaml", "overrides.yaml")


def unfinished_files(folder, job_name: str, output_subdir: str | None) -> list | None:
    """The files of `folder` when it holds only what Hydra and the job's locks wrote before
    the job's work (`.hydra/*.yaml`, `<job>.log`, `.*.lock`); None when it holds anything
    else (a result, a user's file): then it is kept."""
    from pathlib import Path

    files = []
    for p in Path(folder).iterdir():
        if p.is_file() and (p.name == f"{job_name}.log" or
                            p.name.startswith(".") and p.name.endswith(".lock")):
            files.append(p)
        elif output_subdir and p.name == output_subdir and p.is_dir() and \
                all(q.is_file() and q.name in _HYDRA_FILES for q in p.iterdir()):
            files += [*p.iterdir(), p]
        else:
            return None
    return files


def remove_unfinished_run_dir() -> None:
    """After a single run's job was refused or failed: remove its folder (and the day's
    folder above it, if that is then empty) when it holds nothing but what Hydra wrote
    (`unfinished_files`), so no folder without a result is left behind. A multirun's job
    folder may be shared with an identical sweep running alongside and is left as it is
    (without a parquet it holds no result: the report reads none from it)."""
    import contextlib
    from pathlib import Path

    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized():
        return
    hc = HydraConfig.get()
    folder = Path(str(hc.runtime.output_dir))
    if hc.mode != RunMode.RUN or not folder.is_dir():
        return
    files = unfinished_files(folder, str(hc.job.name), hc.output_subdir)
    if files is None:
        return
    with contextlib.suppress(OSError):
        for p in files:
            p.rmdir() if p.is_dir() else p.unlink()
        folder.rmdir()
        if folder.parent.parent.name == "runs":   # <outputs>/runs/<day>: once it is empty
            folder.parent.rmdir()


# ---------------------------------------------------------------- the command factory ----

def command(task: Callable, doc: str, prog: str, hydra_app: bool = True,
            prepare: Callable[[list[str]], list[str]] | None = None) -> Callable:
    """The console script of a command (`cli(argv=None)`, argv defaulting to sys.argv[1:]):
    validate every cell of argv (`guard`), rewrite it with `prepare` (if given), end the
    children on SIGINT/SIGTERM, then run
    `task(cfg)` as the Hydra task of each job (`hydra_app`) or `task(argv)` (the study, which
    runs commands rather than being one). A ConfigError from the task: `fail`, exit code 2."""

    def no_config_error(*args):
        try:
            try:
                return task(*args)
            except BaseException:
                remove_unfinished_run_dir()
                raise
        except ConfigError as err:
            fail(str(err))
        except OSError as err:   # a write that failed mid-run: one line, not a traceback
            fail_on_os_error(err)

    if hydra_app:  # wraps: Hydra names the job (its log file) after the task's module
        job = hydra.main(config_path=str(CONF_DIR), config_name="config",
                         version_base="1.3")(functools.wraps(task)(no_config_error))

    def cli(argv: list[str] | None = None):
        argv = guard(sys.argv[1:] if argv is None else list(argv), doc, prog)
        if prepare is not None:
            argv = prepare(argv)
        handle_signals()
        if not hydra_app:
            return no_config_error(argv)
        sys.argv[1:] = argv
        return job()

    return cli
