"""`python -m dac.report [--results DIR] [--figures DIR]`: render every table and figure.

Executes each notebook of `notebooks/` (jupytext percent `.py` files) with nbclient against a
results folder, and writes their figures (PNG and PDF) and tables (CSV and Markdown) to the
figures folder, plus the executed notebooks under `<figures>/notebooks/`:

    python -m dac.report                                   # outputs/multirun -> outputs/figures
    python -m dac.report --results outputs/multirun/smoke --figures outputs/figures/smoke
    python -m dac.report --only stress --only alerts       # a subset of the notebooks
    python -m dac.report --jobs 1                          # one notebook at a time

Notebooks run `--jobs` at a time (default: one per core), each in its own process and kernel;
their reports print in the notebooks' order.

The notebooks read parquet only (and the correction's CSV training logs). Each has a
parameters cell (RESULTS, FIGURES, TRAINING_LOGS, QUERY) whose defaults come from the
environment variables DAC_RESULTS, DAC_FIGURES, DAC_TRAINING_LOGS and DAC_QUERY; this command
injects a cell after it with the values given here, as papermill does. A notebook whose kind of
result is absent says so (a `[skip]` line) and writes nothing for it.

The notebooks' shared helpers live in `dac.analysis.summary` (loading, variants, repeats, D_TV,
summaries) and `dac.analysis.plotting` (names, colours, saving); this module is the command only.
Default folders come from the config (`paths.multirun`, `paths.figures`,
`paths.artifacts`/correction, honouring DAC_OUTPUTS), relative ones resolve against the
project root. Before any notebook runs, every result file is read once: a missing or empty
results folder, or an unreadable (e.g. truncated) file, is reported and the command exits 2.

A notebook whose inputs have not changed since it last ran without error here is skipped
("up to date"): its fingerprint covers its source, dac's code and configs, and the path,
size and modification time of every result, training log and artifact it can read (the
results folder, the training-log folders, `paths.artifacts`), and the query; `--force`
renders every notebook again. The fingerprints are kept in `<figures>/report-inputs.json`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from dac.analysis.results import ResultsError, read_results
from dac.core.artifacts import atomic_write
from dac.core.config import PROJECT_ROOT as ROOT
from dac.core.config import project_path

NOTEBOOKS = ROOT / "notebooks"
FINGERPRINTS = "report-inputs.json"
# what every notebook's output may depend on besides its own source: the package and configs
CODE_INPUTS = (("dac", "*.py"), ("dac", "*.yaml"), ("conf", "*.yaml"))
# files in those folders that no notebook reads (the study writes its timings after the report)
NOT_INPUTS = {"timings.json"}


# the kernel's own log below errors stays quiet: ipykernel warns on every start that a local
# kernel talks over TCP without encryption (nbclient's default transport), nine lines a report
KERNEL_ARGUMENTS = ["--IPKernelApp.log_level=ERROR"]


def default_folders() -> dict[str, Path]:
    """results and figures folders of the config (honouring DAC_OUTPUTS)."""
    from dac.core.config import paths

    p = paths()
    return {"results": p["multirun"], "figures": p["figures"], "multirun": p["multirun"]}


def default_figures(results: Path, defaults: dict[str, Path] | None = None) -> Path:
    """Where the report of `results` goes when no --figures is given: paths.figures for the
    whole multirun folder, else its own folder below it (a sweep's <sweep_id> path under
    multirun, any other folder's name), so reports of two sweeps never overwrite each
    other's files."""
    defaults = default_folders() if defaults is None else defaults
    results, multirun = Path(results), Path(defaults["multirun"])
    figures = Path(defaults["figures"])
    if results == multirun:
        return figures
    try:
        return figures / results.relative_to(multirun)
    except ValueError:
        return figures / (results.stem if results.is_file() else results.name)


def notebook_paths(only: Iterable[str] = ()) -> list[Path]:
    paths = sorted(NOTEBOOKS.glob("[0-9]*.py"))
    only = list(only)
    if only:
        paths = [p for p in paths if any(o in p.stem for o in only)]
    return paths


# ---------------------------------------------------------------- execution --------------

def _parameters_source(results: Path, figures: Path, training_logs: Path | None,
                       query: str | None) -> str:
    lines = ["# Parameters injected by dac.report",
             f"RESULTS = {str(results)!r}",
             f"FIGURES = {str(figures)!r}"]
    if training_logs is not None:
        lines.append(f"TRAINING_LOGS = {str(training_logs)!r}")
    lines.append(f"QUERY = {query!r}")
    return "\n".join(lines)


def build_notebook(path: Path, results: Path, figures: Path, training_logs: Path | None = None,
                   query: str | None = None):
    """The notebook of a percent-format file, with the injected parameters cell placed after
    the cell tagged `parameters` (or first, if none is tagged)."""
    import jupytext
    import nbformat

    nb = jupytext.read(path)
    cell = nbformat.v4.new_code_cell(
        _parameters_source(results, figures, training_logs, query),
        metadata={"tags": ["injected-parameters"]})
    idx = next((i for i, c in enumerate(nb.cells)
                if "parameters" in c.get("metadata", {}).get("tags", [])), -1)
    nb.cells.insert(idx + 1, cell)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    return nb


def _stream_lines(nb, prefix: str) -> list[str]:
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            if o.get("output_type") == "stream":
                out += [ln for ln in o.get("text", "").splitlines() if ln.startswith(prefix)]
    return out


def execute_notebook(path: Path, results: Path, figures: Path,
                     training_logs: Path | None = None, query: str | None = None,
                     timeout: int = 1200, save_executed: bool = True) -> dict:
    """Run one notebook; returns {name, ok, seconds, wrote, skipped, error}."""
    import nbformat
    from nbclient import NotebookClient

    nb = build_notebook(path, results, figures, training_logs, query)
    t0 = time.perf_counter()
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}},
                            extra_arguments=KERNEL_ARGUMENTS)
    error = None
    try:
        client.execute()
    except Exception as err:  # CellExecutionError and kernel deaths: report, carry on
        error = _short_error(err)
    seconds = time.perf_counter() - t0
    if save_executed:
        out = Path(figures) / "notebooks" / f"{path.stem}.ipynb"
        out.parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, out)
    return {"name": path.stem, "ok": error is None, "seconds": seconds,
            "wrote": [ln.split(" ", 1)[1] for ln in _stream_lines(nb, "[wrote]")],
            "skipped": [ln.split(" ", 1)[1] for ln in _stream_lines(nb, "[skip]")],
            "error": error}


def execute_inprocess(path: Path, results: Path, figures: Path,
                      training_logs: Path | None = None, query: str | None = None) -> dict:
    """Run one notebook's code cells in this process (no kernel; quicker, for tests and
    debugging); same result dict as `execute_notebook`, no executed notebook saved."""
    import contextlib
    import io
    import traceback

    nb = build_notebook(path, results, figures, training_logs, query)
    buf = io.StringIO()
    namespace = {"__name__": "__main__"}
    t0 = time.perf_counter()
    error = None
    with contextlib.redirect_stdout(buf):
        for i, cell in enumerate(c for c in nb.cells if c.cell_type == "code"):
            src = "\n".join(ln for ln in cell.source.splitlines()
                            if not ln.lstrip().startswith(("%", "!")))
            try:
                exec(compile(src, f"<{path.stem} cell {i}>", "exec"), namespace)
            except Exception as err:
                error = f"{type(err).__name__}: {err}"
                traceback.print_exc(file=buf)
                break
    text = buf.getvalue().splitlines()
    return {"name": path.stem, "ok": error is None, "seconds": time.perf_counter() - t0,
            "wrote": [ln.split(" ", 1)[1] for ln in text if ln.startswith("[wrote]")],
            "skipped": [ln.split(" ", 1)[1] for ln in text if ln.startswith("[skip]")],
            "error": error, "output": "\n".join(text)}


def _stat_lines(folder: Path, patterns: Iterable[str]) -> list[str]:
    """"relative path:size:mtime_ns" of every file under `folder` matching a pattern."""
    if not folder.is_dir():
        return []
    out = []
    for pattern in patterns:
        for f in sorted(folder.rglob(pattern)):
            if f.is_file() and f.name not in NOT_INPUTS:
                st = f.stat()
                out.append(f"{folder}/{f.relative_to(folder)}:{st.st_size}:{st.st_mtime_ns}")
    return out


def shared_fingerprint(results: Path, training_logs: Path | None, query: str | None) -> str:
    """The inputs every notebook shares: dac's code and configs (contents), the DAC_* variables,
    the result files, training logs, artifacts and frontier runs a notebook can read (path,
    size, mtime), the query."""
    from dac.core.config import paths

    h = hashlib.sha256()
    for folder, pattern in CODE_INPUTS:
        for f in sorted((ROOT / folder).rglob(pattern)):
            h.update(str(f.relative_to(ROOT)).encode() + b"\0" + f.read_bytes())
    artifacts = Path(paths()["artifacts"])
    folders = [results, results.parent.parent / "artifacts", artifacts]
    if training_logs is not None:
        folders.append(training_logs)
    # the notebooks' other inputs: DAC_* variables (the frontier run, the artifacts they read)
    env = {k: v for k, v in sorted(os.environ.items()) if k.startswith("DAC_")}
    h.update(json.dumps(env).encode())
    folders += [Path(env[k]) for k in ("DAC_ARTIFACTS", "DAC_FRONTIER") if k in env]
    for folder in folders:
        for line in _stat_lines(folder, ("*.parquet", "*.json", "*.log.csv", "*.npz", "*.pt")):
            h.update(line.encode() + b"\n")
    h.update(repr(query).encode())
    return h.hexdigest()


def notebook_fingerprint(path: Path, shared: str) -> str:
    return hashlib.sha256(shared.encode() + path.read_bytes()).hexdigest()


def up_to_date(record: dict | None, fingerprint: str) -> bool:
    """Whether a notebook's last run (its `record` in the fingerprints file) still stands:
    same fingerprint, no error, and every file it wrote still there."""
    return (record is not None and record.get("fingerprint") == fingerprint
            and record.get("ok") is True and all(Path(w).exists() for w in record["wrote"]))


def _short_error(err: Exception) -> str:
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(err))
    lines = [ln for ln in text.splitlines() if ln.strip()]
    tail = [ln for ln in lines if re.match(r"^\w*(Error|Exception)\b", ln)]
    return (tail[-1] if tail else (lines[-1] if lines else repr(err)))[:500]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dac.report", description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", default=os.environ.get("DAC_RESULTS"),
                    help="folder searched (recursively) for result parquet files "
                         "[DAC_RESULTS, else paths.multirun: <DAC_OUTPUTS or outputs>/multirun]")
    ap.add_argument("--figures", default=os.environ.get("DAC_FIGURES"),
                    help="where figures and tables go [DAC_FIGURES, else paths.figures for "
                         "the whole multirun folder, paths.figures/<sweep> for one sweep's]")
    ap.add_argument("--training-logs", default=os.environ.get("DAC_TRAINING_LOGS"),
                    help="folder of the correction's training logs (*.log.csv) [DAC_TRAINING_LOGS,"
                         " else the results folder and paths.artifacts/correction]")
    ap.add_argument("--query", default=os.environ.get("DAC_QUERY"),
                    help="pandas query applied to every result frame, e.g. "
                         "\"choice_mdp == 'mid3'\"")
    ap.add_argument("--only", action="append", default=[],
                    help="run only notebooks whose name contains this (repeatable)")
    ap.add_argument("--timeout", type=int, default=1200, help="per-cell timeout, s")
    ap.add_argument("--inprocess", action="store_true",
                    help="run the notebooks' code in this process instead of a kernel "
                         "(quicker; no executed .ipynb is saved)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="notebooks executed at once, each in its own kernel [the number of "
                         "cores]; --inprocess runs them one after another")
    ap.add_argument("--force", action="store_true",
                    help="render every notebook, also those whose inputs have not changed")
    ap.add_argument("--list", action="store_true", help="list the notebooks and exit")
    args = ap.parse_args(argv)

    paths = notebook_paths(args.only)
    if args.list or not paths:
        for p in paths:
            print(p.relative_to(ROOT))
        if not paths:
            print(f"no notebooks match {args.only} in {NOTEBOOKS}", file=sys.stderr)
            return 2
        return 0
    os.environ.setdefault("MPLBACKEND", "Agg")
    defaults = default_folders()
    results = Path(project_path(args.results or defaults["results"]))
    figures = Path(project_path(args.figures)) if args.figures else \
        default_figures(results, defaults)
    logs = Path(project_path(args.training_logs)) if args.training_logs else None
    try:
        read_results(results)
    except ResultsError as err:
        print(f"error: {err} (run the study first: python -m dac.study experiment=smoke, or "
              "name the folder with --results / DAC_RESULTS)", file=sys.stderr, flush=True)
        return 2
    from dac.cli.entry import writable_problem

    problem = writable_problem(figures)
    if problem:
        print(f"error: cannot write the figures folder {figures}: {problem} (name a writable "
              "one with --figures / DAC_FIGURES)", file=sys.stderr, flush=True)
        return 2
    figures.mkdir(parents=True, exist_ok=True)
    print(f"results: {results}\nfigures: {figures}", flush=True)
    known_file = figures / FINGERPRINTS
    try:
        known = json.loads(known_file.read_text()) if known_file.exists() else {}
    except (OSError, ValueError):
        known = {}   # unreadable: render everything again
    if args.jobs < 1:
        print(f"error: --jobs {args.jobs}: must be >= 1", file=sys.stderr, flush=True)
        return 2
    shared = shared_fingerprint(results, logs, args.query)
    fingerprints = {p.stem: notebook_fingerprint(p, shared) for p in paths}
    todo = [p for p in paths
            if args.force or not up_to_date(known.get(p.stem), fingerprints[p.stem])]
    # the notebooks are independent (each reads results, writes its own files): with
    # several jobs each runs in its own process and kernel, reported in their order
    pool = None
    if len(todo) > 1 and args.jobs > 1 and not args.inprocess:
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=min(args.jobs, len(todo)))
        futures = {p.stem: pool.submit(execute_notebook, p, results, figures, logs,
                                       args.query, args.timeout) for p in todo}
    summary = []
    for p in paths:
        fingerprint = fingerprints[p.stem]
        if p not in todo:
            print(f"--- {p.stem}: up to date (inputs unchanged since its last run; --force "
                  "renders it again)", flush=True)
            summary.append({**known[p.stem], "up_to_date": True})
            continue
        print(f"--- {p.stem} ...", flush=True)
        if pool is not None:
            r = futures[p.stem].result()
        elif args.inprocess:
            r = execute_inprocess(p, results, figures, logs, args.query)
        else:
            r = execute_notebook(p, results, figures, logs, args.query, timeout=args.timeout)
        summary.append(r)
        known[p.stem] = {k: v for k, v in r.items() if k != "output"} | {
            "fingerprint": fingerprint}
        with atomic_write(known_file) as tmp:
            tmp.write_text(json.dumps(known, indent=2))
        files = [w for w in r["wrote"] if not w.endswith(".pdf")]
        state = "ok" if r["ok"] else f"FAILED: {r['error']}"
        print(f"--- {p.stem}: {state} ({r['seconds']:.1f} s, {len(r['wrote'])} files)", flush=True)
        for w in files:
            print(f"    wrote {Path(w).relative_to(figures) if w.startswith(str(figures)) else w}")
        for s in r["skipped"]:
            print(f"    skip  {s}")
    if pool is not None:
        pool.shutdown()
    with atomic_write(figures / "report.json") as tmp:
        tmp.write_text(json.dumps([{k: v for k, v in r.items()
                                    if k not in ("output", "fingerprint")} for r in summary],
                                  indent=2))
    failed = [r["name"] for r in summary if not r["ok"]]
    n_files = sum(len(r["wrote"]) for r in summary)
    print(f"{len(summary) - len(failed)}/{len(summary)} notebooks ran, {n_files} files in "
          f"{figures}" + (f"; failed: {', '.join(failed)} (executed notebooks with the "
                          f"traceback in {figures / 'notebooks'})" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
