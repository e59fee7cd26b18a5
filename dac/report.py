"""`python -m dac.report [--results DIR] [--figures DIR]`: render every table and figure.

Executes each notebook of `notebooks/` (jupytext percent `.py` files) with nbclient against a
results folder, and writes their figures (PNG and PDF) and tables (CSV and Markdown) to the
figures folder, plus the executed notebooks under `<figures>/notebooks/`:

    python -m dac.report                                   # outputs/multirun -> outputs/figures
    python -m dac.report --results outputs/multirun/smoke --figures outputs/figures/smoke
    python -m dac.report --only stress --only alerts       # a subset of the notebooks

The notebooks read parquet only (and the correction's CSV training logs). Each has a
parameters cell (RESULTS, FIGURES, TRAINING_LOGS, QUERY) whose defaults come from the
environment variables DAC_RESULTS, DAC_FIGURES, DAC_TRAINING_LOGS and DAC_QUERY; this command
injects a cell after it with the values given here, as papermill does. A notebook whose kind of
result is absent says so (a `[skip]` line) and writes nothing for it.

The notebooks' shared helpers live in `dac.analysis` (loading, variants, repeats, D_TV,
summaries) and `dac.plotting` (names, colours, saving); this module is the command only.
Default folders come from the config (`paths.multirun`, `paths.figures`,
`paths.artifacts`/correction, honouring DAC_OUTPUTS), relative ones resolve against the
project root. Before any notebook runs, every result file is read once: a missing or empty
results folder, or an unreadable (e.g. truncated) file, is reported and the command exits 2.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from dac.config import PROJECT_ROOT as ROOT
from dac.config import project_path
from dac.results import ResultsError, read_results

NOTEBOOKS = ROOT / "notebooks"


def default_folders() -> dict[str, Path]:
    """results and figures folders of the config (honouring DAC_OUTPUTS)."""
    from dac.config import paths

    p = paths()
    return {"results": p["multirun"], "figures": p["figures"]}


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
                            resources={"metadata": {"path": str(ROOT)}})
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
                    help="where figures and tables go [DAC_FIGURES, else paths.figures]")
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
    figures = Path(project_path(args.figures or defaults["figures"]))
    logs = Path(project_path(args.training_logs)) if args.training_logs else None
    try:
        read_results(results)
    except ResultsError as err:
        print(f"error: {err} (run the study first: python -m dac.study experiment=smoke, or "
              "name the folder with --results / DAC_RESULTS)", file=sys.stderr, flush=True)
        return 2
    from dac.entry import writable_problem

    problem = writable_problem(figures)
    if problem:
        print(f"error: cannot write the figures folder {figures}: {problem} (name a writable "
              "one with --figures / DAC_FIGURES)", file=sys.stderr, flush=True)
        return 2
    figures.mkdir(parents=True, exist_ok=True)
    print(f"results: {results}\nfigures: {figures}", flush=True)
    summary = []
    for p in paths:
        print(f"--- {p.stem} ...", flush=True)
        if args.inprocess:
            r = execute_inprocess(p, results, figures, logs, args.query)
        else:
            r = execute_notebook(p, results, figures, logs, args.query, timeout=args.timeout)
        summary.append(r)
        files = [w for w in r["wrote"] if not w.endswith(".pdf")]
        state = "ok" if r["ok"] else f"FAILED: {r['error']}"
        print(f"--- {p.stem}: {state} ({r['seconds']:.1f} s, {len(r['wrote'])} files)", flush=True)
        for w in files:
            print(f"    wrote {Path(w).relative_to(figures) if w.startswith(str(figures)) else w}")
        for s in r["skipped"]:
            print(f"    skip  {s}")
    (figures / "report.json").write_text(
        json.dumps([{k: v for k, v in r.items() if k != "output"} for r in summary], indent=2))
    failed = [r["name"] for r in summary if not r["ok"]]
    n_files = sum(len(r["wrote"]) for r in summary)
    print(f"{len(summary) - len(failed)}/{len(summary)} notebooks ran, {n_files} files in "
          f"{figures}" + (f"; failed: {', '.join(failed)} (executed notebooks with the "
                          f"traceback in {figures / 'notebooks'})" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
