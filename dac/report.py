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
injects a cell after it with the values given here, as papermill does. A notebook whose data
is missing says so (a `[skip]` line) and writes nothing for it; it never fails for that.

The helpers the notebooks share live here: finding and classifying result files, CAS names
and colours, mean and standard error over seeds, D_TV against No CAS, saving figures.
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

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
DEFAULT_RESULTS = "outputs/multirun"
DEFAULT_FIGURES = "outputs/figures"
DEFAULT_TRAINING_LOGS = "outputs/artifacts/correction"

KINDS = ("airspace", "stress", "alerts", "slices", "trajectories", "training")
# columns that identify a result kind when a file has no `sim` column
_KIND_COLUMNS = {
    "airspace": {"cas", "rate", "nmac_paper", "route_len_norm"},
    "stress": {"cas", "n_aircraft", "p_nmac"},
    "alerts": {"cas", "n_intruders", "alert_freq"},
    "trajectories": {"cas", "aircraft", "t", "x", "y"},
    "slices": {"cas", "x", "y", "advisory"},
    "training": {"step", "episode_return"},
}
ENCOUNTER_BINS = ("enc_1", "enc_2", "enc_3", "enc_4", "enc_5", "enc_6plus")
ENCOUNTER_LABELS = ("1", "2", "3", "4", "5", "≥6")
ACTION_NAMES = ("SR", "WR", "MAINTAIN", "WL", "SL", "COC")

CAS_LABELS = {
    "nocas": "No CAS",
    "vicas_multi": "VICASMulti",
    "vicas_closest": "VICASClosest",
    "vicas_sum": "VICASSum",
    "corrected_sector": "CorrectedSector",
    "corrected_closest": "CorrectedClosest",
    "mvp": "MVP",
}
# the paper's colours (black, blue, red, magenta, pink), a little darker so they print
CAS_COLORS = {
    "nocas": "#000000",
    "vicas_multi": "#1f4fd1",
    "vicas_closest": "#d62728",
    "vicas_sum": "#2ca02c",
    "corrected_sector": "#c000c0",
    "corrected_closest": "#ff7fbf",
    "mvp": "#e69f00",
}
_EXTRA_COLORS = ("#8c564b", "#17becf", "#bcbd22", "#7f7f7f", "#ff7f0e", "#9467bd")
# override keys that name a sweep cell rather than a variant of the study
_CELL_KEYS = {"cas", "rate", "seed", "sim", "sweep_id", "paths.outputs", "paths.artifacts",
              "hydra.launcher.n_jobs", "hydra/launcher", "device",
              # a corrected CAS's trained network: a sample, like the traffic seed
              "cas.train_seed"}


# ---------------------------------------------------------------- paths ------------------

def resolve(path) -> Path:
    """`path` as given if absolute or present from the current directory, else under the
    repository root (so a notebook opened from notebooks/ finds outputs/)."""
    p = Path(path).expanduser()
    if p.is_absolute() or p.exists():
        return p
    return ROOT / p


def notebook_paths(only: Iterable[str] = ()) -> list[Path]:
    paths = sorted(NOTEBOOKS.glob("[0-9]*.py"))
    only = list(only)
    if only:
        paths = [p for p in paths if any(o in p.stem for o in only)]
    return paths


# ---------------------------------------------------------------- loading ----------------

def kind_of(df: pd.DataFrame) -> str | None:
    """Which experiment a result frame holds: its `sim` column, else its columns."""
    for col in ("sim",):
        if col in df and df[col].notna().any():
            value = str(df[col].dropna().iloc[0])
            if value in KINDS:
                return value
    cols = set(df.columns)
    for kind, needed in _KIND_COLUMNS.items():  # trajectories before slices: both have x, y
        if needed <= cols:
            return kind
    if "choice_sim" in df and df["choice_sim"].notna().any():
        value = str(df["choice_sim"].dropna().iloc[0])
        if value in KINDS:
            return value
    return None


def parquet_files(path) -> list[Path]:
    path = resolve(path)
    if path.is_file():
        return [path]
    return sorted(path.rglob("*.parquet")) if path.is_dir() else []


def load_results(path) -> pd.DataFrame:
    """Every parquet under `path` in one frame (`dac.results.load_results` when present)."""
    try:
        from dac.results import load_results as _load
        return _load(resolve(path))
    except ImportError:
        files = parquet_files(path)
        if not files:
            return pd.DataFrame()
        return pd.concat([pd.read_parquet(p).assign(path=str(p)) for p in files],
                         ignore_index=True)


def load_kind(path, kind: str, query: str | None = None, verbose: bool = True
              ) -> pd.DataFrame:
    """Rows of experiment `kind` from every parquet under `path` (files classified one by
    one, so experiments with different columns do not mix), with a `path` column and the
    `label`/`variant` columns of `add_labels`. Empty frame if there are none."""
    frames = []
    for p in parquet_files(path):
        try:
            df = pd.read_parquet(p)
        except Exception as err:  # a damaged or half-written file: skip it, say so
            if verbose:
                print(f"[warn] cannot read {p}: {err}")
            continue
        if kind_of(df) == kind:
            frames.append(df.assign(path=str(p)))
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    if query:
        df = df.query(query)
    if "cas" not in df:
        return df
    df = add_labels(df, verbose=verbose)
    return drop_repeats(df, kind, verbose=verbose)


# what identifies one result row of each kind (with `cas` and `variant`)
CELL_KEYS = {"airspace": ("rate", "seed", "train_seed"),
             "stress": ("n_aircraft", "seed", "train_seed"),
             "alerts": ("n_intruders", "seed", "train_seed"), "slices": ("x", "y", "train_seed"),
             "trajectories": ("aircraft", "t", "train_seed")}


def drop_repeats(df: pd.DataFrame, kind: str, verbose: bool = True) -> pd.DataFrame:
    """Keep one row per cell (the newest file's) where the same cell was run more than once
    (e.g. two sweeps with the same settings), so a repeat is not counted as another seed."""
    keys = ["cas", "variant", *(k for k in CELL_KEYS.get(kind, ()) if k in df)]
    if len(keys) <= 2 or "path" not in df:
        return df
    mtime = {p: os.path.getmtime(p) for p in df["path"].unique()}
    df = df.assign(_mtime=df["path"].map(mtime)).sort_values("_mtime", kind="stable")
    out = df.drop_duplicates(keys, keep="last").drop(columns="_mtime")
    if verbose and len(out) < len(df):
        print(f"[note] {kind}: {len(df) - len(out)} repeated rows (same cell run again) "
              "dropped, keeping the newest file's")
    return out.sort_index()


def read_config(path):
    """The resolved config stored in a result file's metadata (None if absent)."""
    try:
        from dac.results import read_config as _read
        return _read(path)
    except Exception:
        return None


def _variant_tokens(overrides: str) -> tuple[str, ...]:
    out = []
    for tok in str(overrides or "").split():
        key = tok.split("=", 1)[0].lstrip("+~")
        if key not in _CELL_KEYS and not key.startswith("hydra"):
            out.append(tok)
    return tuple(sorted(out))


def add_labels(df: pd.DataFrame, verbose: bool = True) -> pd.DataFrame:
    """Add `variant` (the job overrides that are not a sweep cell, only where results hold
    more than one variant; "" otherwise) and `label` (the paper's CAS name, plus the variant
    where there is one)."""
    df = df.copy()
    if "overrides" in df:
        tokens = df["overrides"].map(_variant_tokens)
        distinct = sorted(set(tokens))
        if len(distinct) > 1:
            common = set.intersection(*(set(t) for t in distinct))
            df["variant"] = [" ".join(t for t in ts if t not in common) for ts in tokens]
            if verbose:
                print(f"[note] {len(distinct)} variants of the study in these results "
                      f"(grouped separately): {sorted(set(df['variant']))}")
        else:
            df["variant"] = ""
    else:
        df["variant"] = ""
    df["label"] = [cas_label(c) + (f" [{v}]" if v else "") for c, v in
                   zip(df["cas"], df["variant"], strict=True)]
    return df


def training_logs(*dirs, verbose: bool = True) -> pd.DataFrame:
    """Every training log (`*.log.csv`, or a parquet with step/episode_return columns) under
    the folders `dirs`, with a `run` column: the encoding and training length read from the
    artifact's key (`<hash>.pt.json`) when it is there, else the file name."""
    frames = []
    seen = set()
    for d in dirs:
        if d is None:
            continue
        d = resolve(d)
        if not d.exists():
            continue
        files = [d] if d.is_file() else sorted(d.rglob("*.log.csv")) + sorted(d.rglob("*.parquet"))
        for p in files:
            if p.resolve() in seen:
                continue
            seen.add(p.resolve())
            try:
                df = pd.read_csv(p) if p.suffix == ".csv" else pd.read_parquet(p)
            except Exception as err:
                if verbose:
                    print(f"[warn] cannot read {p}: {err}")
                continue
            if kind_of(df) != "training" or df.empty:
                continue
            frames.append(df.assign(run=_training_run_label(p), path=str(p)))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _training_run_label(p: Path) -> str:
    stem = p.name.split(".")[0]
    key_file = p.with_name(f"{stem}.pt.json")
    label = stem
    if key_file.exists():
        try:
            key = json.loads(key_file.read_text())
            corr = key.get("correction", {})
            enc = corr.get("encoding", "?")
            steps = corr.get("dqn", {}).get("total_steps")
            label = f"{enc} ({stem[:6]}, {int(steps):,} steps)" if steps else f"{enc} ({stem[:6]})"
        except Exception:
            pass
    partial = p.with_name(f"{stem}.partial.pt")
    if partial.exists():
        label += " [in progress]"
    return label


# ---------------------------------------------------------------- names, colours ---------

def cas_label(name: str) -> str:
    return CAS_LABELS.get(str(name), str(name))


def cas_sort_key(name: str) -> tuple[int, str]:
    order = list(CAS_LABELS)
    return (order.index(name) if name in order else len(order), str(name))


def ordered(df: pd.DataFrame, col: str = "cas") -> list:
    """The distinct (cas, label) pairs of `df` in the paper's order."""
    pairs = df[["cas", "label"]].drop_duplicates() if "label" in df else \
        df[[col]].drop_duplicates().assign(label=lambda d: d[col].map(cas_label))
    pairs = sorted(pairs.itertuples(index=False), key=lambda r: (cas_sort_key(r[0]), r[1]))
    return [tuple(p) for p in pairs]


def palette(df: pd.DataFrame) -> dict[str, str]:
    """Colour per `label`: the CAS's paper colour for the first variant of each CAS, spare
    colours for further variants."""
    colors, used, spare = {}, set(), iter(_EXTRA_COLORS * 4)
    for cas, label in ordered(df):
        if cas in CAS_COLORS and cas not in used:
            colors[label] = CAS_COLORS[cas]
            used.add(cas)
        else:
            colors[label] = next(spare)
    return colors


# ---------------------------------------------------------------- statistics -------------

def mean_se(x) -> tuple[float, float]:
    """Mean and standard error (ddof 1) of the finite values; se is NaN for one value."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    if x.size == 1:
        return float(x[0]), float("nan")
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))


def add_d_tv(df: pd.DataFrame, reference: str = "nocas") -> pd.DataFrame:
    """`d_tv` per airspace row: half the L1 distance between its encounter distribution and
    the reference CAS's at the same rate and seed (same variant where the reference has it;
    else the reference's mean distribution at that rate). NaN without a reference."""
    out = df.copy()
    bins = [b for b in ENCOUNTER_BINS if b in df]
    if len(bins) != len(ENCOUNTER_BINS):
        out["d_tv"] = np.nan
        return out
    ref = df[df["cas"] == reference]

    def norm(a):
        a = np.asarray(a, dtype=float)
        s = a.sum(axis=-1, keepdims=True)
        return np.divide(a, s, out=np.full_like(a, np.nan), where=s > 0)

    by_key = {(r.rate, r.seed, r.variant): norm(r_bins) for r, r_bins in
              zip(ref.itertuples(), ref[bins].to_numpy(float), strict=True)}
    by_seed: dict = {}
    for (rate, seed, _), v in by_key.items():
        by_seed.setdefault((rate, seed), []).append(v)
    by_rate: dict = {}
    for (rate, _, _), v in by_key.items():
        by_rate.setdefault(rate, []).append(v)
    d = []
    for r, p in zip(out.itertuples(), norm(out[bins].to_numpy(float)), strict=True):
        q = by_key.get((r.rate, r.seed, r.variant))
        if q is None and len(by_seed.get((r.rate, r.seed), [])) == 1:
            q = by_seed[(r.rate, r.seed)][0]
        if q is None and (r.rate in by_rate):
            q = np.nanmean(by_rate[r.rate], axis=0)
        d.append(0.5 * float(np.abs(p - q).sum()) if q is not None else np.nan)
    out["d_tv"] = d
    return out


AIRSPACE_VALUES = ("nmac_paper", "nmac_events_per_fh", "route_len_norm", "d_tv", "alert_frac",
                   "mean_airborne", "flights_arrived")


def airspace_summary(df: pd.DataFrame, values=AIRSPACE_VALUES) -> pd.DataFrame:
    """Mean and s.e. over seeds per (cas, label, rate): `<value>`, `<value>_se`, `seeds`,
    and the mean encounter distribution (enc_* columns)."""
    if "d_tv" not in df:
        df = add_d_tv(df)
    rows = []
    for (cas, label, rate), g in df.groupby(["cas", "label", "rate"], sort=False):
        row = {"cas": cas, "label": label, "rate": rate, "seeds": g["seed"].nunique()}
        for v in values:
            if v in g:
                row[v], row[f"{v}_se"] = mean_se(g[v])
        for b in ENCOUNTER_BINS:
            if b in g:
                row[b] = float(g[b].mean())
        rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["_o"] = out["cas"].map(cas_sort_key)
    return out.sort_values(["_o", "label", "rate"]).drop(columns="_o").reset_index(drop=True)


def pooled_proportion(g: pd.DataFrame, p: str, n: str) -> tuple[float, float]:
    """A proportion pooled over rows with `n` trials each, and its binomial s.e."""
    trials = g[n].to_numpy(float)
    total = trials.sum()
    if total <= 0:
        return float("nan"), float("nan")
    pp = float((g[p].to_numpy(float) * trials).sum() / total)
    return pp, float(np.sqrt(max(pp * (1 - pp), 0.0) / total))


def pareto_mask(x, y) -> np.ndarray:
    """Points not dominated (lower x and lower y are better)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.ones(x.size, bool)
    for i in range(x.size):
        keep[i] = not np.any((x <= x[i]) & (y <= y[i]) & ((x < x[i]) | (y < y[i])))
    return keep


# ---------------------------------------------------------------- output -----------------

def skip(message: str) -> None:
    """Say that a figure or table is skipped (missing data); dac.report collects these."""
    print(f"[skip] {message}", flush=True)


def setup_plots() -> None:
    """Seaborn's whitegrid look (matplotlib's bundled copy of the style, which spares the
    notebooks seaborn's 2 s import of scipy.stats) and print-friendly defaults."""
    import matplotlib
    import matplotlib.pyplot as plt

    plt.style.use("seaborn-v0_8-whitegrid")
    matplotlib.rcParams.update({"figure.dpi": 110, "savefig.dpi": 150,
                                "savefig.bbox": "tight", "pdf.fonttype": 42,
                                "font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11,
                                "legend.fontsize": 10, "legend.frameon": True,
                                "axes.edgecolor": "0.7", "axes.linewidth": 1.0})


def save_figure(fig, name: str, figures) -> list[Path]:
    """Write `fig` as `<figures>/<name>.png` and `.pdf`, show it in the notebook, close it."""
    import matplotlib.pyplot as plt

    figures = resolve(figures)
    figures.mkdir(parents=True, exist_ok=True)
    paths = [figures / f"{name}.{ext}" for ext in ("png", "pdf")]
    for p in paths:
        fig.savefig(p)
        print(f"[wrote] {p}", flush=True)
    try:
        from IPython import get_ipython
        from IPython.display import Image, display

        if get_ipython() is not None:  # the saved PNG, whatever the matplotlib backend
            display(Image(filename=str(paths[0])))
    except ImportError:
        pass
    plt.close(fig)
    return paths


def save_table(df: pd.DataFrame, name: str, figures, markdown: str | None = None
               ) -> list[Path]:
    """Write `df` as `<figures>/<name>.csv`, and `markdown` (or df as Markdown) as `.md`."""
    figures = resolve(figures)
    figures.mkdir(parents=True, exist_ok=True)
    csv, md = figures / f"{name}.csv", figures / f"{name}.md"
    df.to_csv(csv, index=False)
    md.write_text((markdown if markdown is not None else to_markdown(df)) + "\n")
    for p in (csv, md):
        print(f"[wrote] {p}", flush=True)
    return [csv, md]


def to_markdown(df: pd.DataFrame) -> str:
    """A GitHub Markdown table (no `tabulate` needed); floats to 4 significant digits."""
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    def cell(v) -> str:
        if isinstance(v, float | np.floating):
            return "" if np.isnan(v) else f"{v:.4g}"
        return str(v)

    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(cell(v) for v in row) + " |")
    return "\n".join(lines)


def fmt_pm(value: float, se: float = float("nan"), decimals: int | None = None) -> str:
    """`value ± se` with `decimals` decimals (default: 3 significant digits of the value);
    just the value where se is NaN, `-` when the value is NaN."""
    if value is None or not np.isfinite(value):
        return "-"
    if decimals is None:
        decimals = max(0, 2 - int(np.floor(np.log10(abs(value))))) if value else 3
        decimals = min(decimals, 6)
    if se is None or not np.isfinite(se):
        return f"{value:.{decimals}f}"
    return f"{value:.{decimals}f} ± {se:.{decimals}f}"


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
        out = resolve(figures) / "notebooks" / f"{path.stem}.ipynb"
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
    ap.add_argument("--results", default=os.environ.get("DAC_RESULTS", DEFAULT_RESULTS),
                    help="folder searched (recursively) for result parquet files "
                         f"[DAC_RESULTS or {DEFAULT_RESULTS}]")
    ap.add_argument("--figures", default=os.environ.get("DAC_FIGURES", DEFAULT_FIGURES),
                    help=f"where figures and tables go [DAC_FIGURES or {DEFAULT_FIGURES}]")
    ap.add_argument("--training-logs", default=os.environ.get("DAC_TRAINING_LOGS"),
                    help="folder of the correction's training logs (*.log.csv) [DAC_TRAINING_LOGS,"
                         f" else the results folder and {DEFAULT_TRAINING_LOGS}]")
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
    results = resolve(args.results).resolve()
    figures = resolve(args.figures).resolve()
    logs = resolve(args.training_logs).resolve() if args.training_logs else None
    if not results.exists():
        print(f"[warn] results folder {results} does not exist: every notebook will skip; "
              "run the study first (python -m dac.study experiment=smoke)", flush=True)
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
