"""Results kept in the repository, and the pages written from them.

    python -m dac.publish export paper --from outputs/multirun/paper    # -> results/paper/
    python -m dac.publish pages            # rewrite every generated block of README and docs/
    python -m dac.publish pages --check    # exit 1 on a stale block or a hand-typed table
    python -m dac.publish figures          # render the registered figures into docs/figures/
    python -m dac.publish figures --check  # exit 1 when a figure's plotted numbers differ
    python -m dac.publish restore paper    # the committed networks into the artifact cache
    python -m dac.publish restore verdict --runs   # and its rows as done cells: it resumes
    python -m dac.publish verify paper     # do the committed rows' keys match today's code?

`export` keeps, per experiment, the compact per-run rows of every kind (no time series), the
held-out w_c selection runs, the networks those runs flew (with their key configs and
training logs) and a manifest (commands, stage times, code states, the machine). `pages`
regenerates each `<!-- dac:table NAME -->` block of README.md and docs/**/*.md from those
files (`dac.analysis.tables`); `--check` is what CI runs. `figures` renders each figure of
`dac.analysis.figures.REGISTRY` from the same files, a CSV of the numbers it plots beside
each PNG; its `--check` compares those CSVs with a fresh render. `restore` copies the committed
networks into `paths.artifacts`, so re-flying a committed cell trains nothing.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path

import pandas as pd

from dac.analysis import figures, pages, tables
from dac.analysis import summary as analysis
from dac.analysis.results import WC_SELECTION_DIR, ResultsError
from dac.core.artifacts import atomic_write
from dac.core.config import PROJECT_ROOT, ConfigError, paths
from dac.core.provenance import code_state

# the kinds kept per experiment (the training logs travel with the networks)
KINDS = tuple(k for k in analysis.KINDS if k != "training")
# a network, its key config (dac.core.artifacts) and its training log
NETWORK_FILES = (".pt", ".pt.json", ".log.csv")
# the JSON records a run writes beside its sweeps, kept in the manifest under these keys
RUN_RECORDS = (("timings.json", "timings"), ("wc_selection.json", "wc_selection"),
               ("verdict.json", "verdict"), ("surveillance.json", "surveillance"))


def machine() -> dict:
    """What the experiment ran on, in words and fields."""
    import numpy
    import torch

    cpus = os.cpu_count() or 0
    return {"summary": f"{cpus} cores, {platform.machine()}, Python {platform.python_version()}",
            "platform": platform.platform(), "processor": platform.processor(), "cpus": cpus,
            "python": platform.python_version(), "numpy": numpy.__version__,
            "torch": torch.__version__}


def _compact(df: pd.DataFrame, source: Path) -> pd.DataFrame:
    """Rows as committed: the source file relative to the sweep folder instead of the local
    path; the labels are recomputed when the rows are read back."""
    rel = df["path"].map(lambda p: os.path.relpath(p, source))
    return df.drop(columns=[c for c in ("path", "label", "variant") if c in df]).assign(
        source=rel)


def _network_files(keys, artifacts: Path) -> list[Path]:
    out, missing = [], []
    for key in sorted(k for k in keys if k):
        files = [artifacts / "correction" / f"{key}{s}" for s in NETWORK_FILES]
        if not files[0].exists():
            missing.append(key)
        out += [f for f in files if f.exists()]
    if missing:
        raise ConfigError(f"--artifacts {artifacts}: no network file for key(s) "
                          f"{', '.join(missing)}; export from the outputs that flew them")
    return out


def _load_sources(sources: list[Path]) -> dict[str, pd.DataFrame]:
    """Every kind's rows of the sweep folders `sources` (repeats dropped, labelled), with the
    source file relative to the outputs folder."""
    frames: dict[str, list[pd.DataFrame]] = {}
    for source in sources:
        base = source.parent
        for kind in KINDS:
            df = analysis.load_kind(source, kind, verbose=False)
            if not df.empty:
                frames.setdefault(kind, []).append(_compact(df, base))
        selection = analysis.load_kind(source, "airspace", verbose=False, selection=True)
        if not selection.empty:
            frames.setdefault("airspace_selection", []).append(_compact(selection, base))
    return {k: pd.concat(v, ignore_index=True) for k, v in frames.items()}


def _trained_not_flown(sources, artifacts: Path, flown: set) -> set:
    """Networks a staged run trained but has not flown yet (a verdict's `network_keys` in
    its verdict.json whose file exists), so the next sitting restores instead of retraining."""
    keys = set()
    for source in sources:
        settings = source / "verdict.json"
        if settings.exists():
            keys |= set(json.loads(settings.read_text()).get("network_keys", []))
    return {k for k in keys - flown
            if (artifacts / "correction" / f"{k}{NETWORK_FILES[0]}").exists()}


def export(name: str, sources, artifacts: Path, commands: list[str],
           root: Path = tables.RESULTS_DIR, extra: dict | None = None) -> Path:
    """Write results/<name>/ from the sweep folder(s) `sources` (atomically: a temp folder
    renamed over the old one). Returns the folder."""
    sources = [Path(s).resolve() for s in ([sources] if isinstance(sources, (str, Path))
                                           else sources)]
    missing = [str(s) for s in sources if not s.is_dir()]
    if missing:
        raise ResultsError(f"no sweep folder {', '.join(missing)}")
    frames = _load_sources(sources)
    if not frames:
        raise ResultsError(f"no result rows under {', '.join(map(str, sources))}")
    rows = pd.concat(frames.values(), ignore_index=True)
    net_keys = {k for k in rows.get("network_key", pd.Series(dtype=str)).dropna() if k}
    nets = _network_files(net_keys, Path(artifacts))
    trained = _trained_not_flown(sources, Path(artifacts), net_keys)
    nets += _network_files(trained, Path(artifacts))
    final = Path(root) / name
    tmp = final.with_name(f".{name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "networks").mkdir(parents=True)
    for kind, df in frames.items():
        out = tmp / (f"{WC_SELECTION_DIR}/airspace.parquet" if kind == "airspace_selection"
                     else f"{kind}.parquet")
        out.parent.mkdir(parents=True, exist_ok=True)
        df.to_parquet(out, index=False)
    for f in nets:
        shutil.copy2(f, tmp / "networks" / f.name)
    found = {}
    for fname, key in RUN_RECORDS:
        for source in sources:
            if (source / fname).exists() and key not in found:
                found[key] = json.loads((source / fname).read_text())
    manifest = {
        "name": name, "sources": [str(s) for s in sources], "commands": commands,
        "exported_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "exported_by": code_state(),
        "code_states": analysis.code_states(rows).to_dict("records"),
        "kinds": {k: len(v) for k, v in frames.items()},
        "networks": sorted(net_keys), "networks_not_yet_flown": sorted(trained),
        "machine": machine(), **found, **(extra or {}),
    }
    (tmp / tables.MANIFEST).write_text(json.dumps(manifest, indent=1, default=str) + "\n")
    if final.exists():
        old = final.with_name(f".{name}.old")
        shutil.rmtree(old, ignore_errors=True)
        final.rename(old)
        tmp.rename(final)
        shutil.rmtree(old)
    else:
        tmp.rename(final)
    return final


def stale_rows(name: str, root: Path = tables.RESULTS_DIR, per_group: int = 1) -> list[dict]:
    """Committed rows whose result key today's code would no longer give: a sample of
    `per_group` rows per (kind, cas, rate) recomposed from their stored overrides (Hydra's
    own overrides left out). Each entry: overrides, stored key, today's key (or the error)."""
    from dac.analysis.results import result_keys
    from dac.core.config import compose

    folder = tables.experiment_dir(name, root)
    out = []
    for f in sorted(folder.rglob("*.parquet")):
        df = pd.read_parquet(f)
        if "result_key" not in df or "overrides" not in df:
            continue
        group = [c for c in ("cas", "rate", "n_aircraft", "n_intruders") if c in df]
        sample = df.groupby(group, dropna=False).head(per_group) if group else df.head(1)
        for row in sample.itertuples():
            tokens = [t for t in str(row.overrides).split() if not t.startswith("hydra")]
            try:
                now = result_keys(compose(tokens))["result_key"]
            except Exception as err:      # a key or option that no longer exists
                now = f"{type(err).__name__}: {err}"
            if now != row.result_key:
                out.append({"file": str(f.relative_to(folder)), "overrides": row.overrides,
                            "stored": row.result_key, "now": now})
    return out


def restore_runs(name: str, outputs: Path, root: Path = tables.RESULTS_DIR) -> list[Path]:
    """Write the committed rows of `name` back as the result files of their cells under
    `outputs` (the folder the export's sources sat in: `source` is relative to it), each
    with its stored keys, so a staged experiment resumes on another machine: the sweeps skip
    those cells as done. Files already there are kept. Time series are not committed, so a
    cell that wants one flies again."""
    from dac.analysis.results import KEY_COLUMNS, write_parquet

    folder = tables.experiment_dir(name, root)
    done = []
    runs = set()
    for f in sorted(folder.rglob("*.parquet")):
        if "networks" in f.relative_to(folder).parts:
            continue
        df = pd.read_parquet(f)
        if "source" not in df or not set(KEY_COLUMNS) <= set(df):
            continue
        for source, rows in df.groupby("source", sort=True):
            target = Path(outputs) / str(source)
            runs.add(Path(outputs) / Path(str(source)).parts[0])
            if target.exists():
                continue
            rows = rows.drop(columns="source").dropna(axis=1, how="all")
            keys = {k: ("" if pd.isna(rows[k].iloc[0]) else str(rows[k].iloc[0]))
                    for k in KEY_COLUMNS if k in rows}
            for k in KEY_COLUMNS:
                keys.setdefault(k, "")
            write_parquet(rows.reset_index(drop=True), target, keys=keys)
            done.append(target)
    # the run's records (stage times of earlier sittings, its choices) back beside its
    # sweeps, so the next sitting adds to them instead of starting them afresh
    m = tables.manifest(name, root)
    for run in sorted(runs):
        for fname, key in RUN_RECORDS:
            if key in m and not (run / fname).exists():
                run.mkdir(parents=True, exist_ok=True)
                with atomic_write(run / fname) as tmp:
                    tmp.write_text(json.dumps(m[key], indent=2))
                done.append(run / fname)
    return done


def restore(name: str, artifacts: Path, root: Path = tables.RESULTS_DIR) -> list[Path]:
    """Copy the committed networks of `name` into the artifact cache (existing files kept)."""
    src = tables.experiment_dir(name, root) / "networks"
    dest = Path(artifacts) / "correction"
    dest.mkdir(parents=True, exist_ok=True)
    done = []
    for f in sorted(src.iterdir()):
        target = dest / f.name
        if not target.exists():
            with atomic_write(target) as tmp:
                shutil.copy2(f, tmp)
            done.append(target)
    return done


def render_pages(root: Path, results: Path, check: bool) -> int:
    """Regenerate every page under `root`; with `check`, write nothing and return 1 if a
    page would change or holds a table of numbers outside a block."""
    gens = tables.generators(results)
    stale, strays, legacy = [], [], 0
    for page in pages.pages(root):
        text = page.read_text()
        new = pages.render(text, gens)
        rel = page.relative_to(root)
        strays += pages.stray_tables(new, str(rel))
        legacy += len(pages.legacy_blocks(new))
        if new == text:
            continue
        if check:
            stale.append(rel)
            diff = difflib.unified_diff(text.splitlines(), new.splitlines(), f"{rel} (page)",
                                        f"{rel} (regenerated)", lineterm="", n=0)
            print("\n".join(list(diff)[:40]))
        else:
            with atomic_write(page) as tmp:
                tmp.write_text(new)
            print(f"wrote {rel}")
    for s in strays:
        print(f"{s.page}:{s.line}: a table of numbers outside a generated block: {s.text}")
    print(f"{len(pages.pages(root))} pages, {len(gens)} generated tables available, "
          f"{legacy} legacy (hand-copied) blocks still to regenerate"
          + (f"; {len(stale)} stale page(s): {', '.join(map(str, stale))}" if stale else ""))
    return 1 if (stale or strays) else 0


def render_figures(check: bool, names=None, root: Path = PROJECT_ROOT,
                   results: Path | None = None) -> int:
    """Render the registered figures `names` (default all) from the committed results into
    `root`; with `check`, write nothing there and return 1 if a figure's CSV (the numbers it
    plots) differs from a fresh render, or its PNG or CSV is missing."""
    names = list(names or sorted(figures.REGISTRY))
    for n in names:
        figures.spec(n)                 # an unknown name fails before anything renders
    if check:
        diffs = figures.check(names, results, root)
        for d in diffs:
            print(d)
        print(f"{len(names)} figure(s) checked" + (f"; {len(diffs)} difference(s)" if diffs
                                                    else ", each plots what the results give"))
        return 1 if diffs else 0
    for n in names:
        png, csv = figures.render(n, root, results)
        print(f"wrote {png.relative_to(root)} and {csv.name}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dac.publish", description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    ex = sub.add_parser("export", help="keep an experiment's results in results/<name>/")
    ex.add_argument("name")
    ex.add_argument("--from", dest="sources", action="append", required=True,
                    help="a sweep folder (repeatable)")
    ex.add_argument("--artifacts", default=None, help="artifact cache (default paths.artifacts)")
    ex.add_argument("--command", action="append", default=[],
                    help="a command that produced the results (repeatable)")
    vf = sub.add_parser("verify", help="do the committed rows' result keys still match?")
    vf.add_argument("name")
    pg = sub.add_parser("pages", help="regenerate the generated blocks of README and docs/")
    pg.add_argument("--check", action="store_true", help="write nothing; exit 1 on a diff")
    fg = sub.add_parser("figures", help="render the registered figures into docs/figures/")
    fg.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 when a figure's plotted numbers differ")
    fg.add_argument("--only", action="append", default=[], metavar="NAME",
                    help="this figure only (repeatable; default every registered one: "
                         f"{', '.join(sorted(figures.REGISTRY))})")
    rs = sub.add_parser("restore", help="the committed networks into the artifact cache")
    rs.add_argument("name")
    rs.add_argument("--artifacts", default=None)
    rs.add_argument("--runs", nargs="?", const="", default=None, metavar="OUTPUTS",
                    help="also write the committed rows back as cell result files under "
                         "OUTPUTS (default paths.multirun), so the run resumes")
    args = ap.parse_args(argv)
    try:
        if args.what == "export":
            out = export(args.name, [Path(s) for s in args.sources],
                         Path(args.artifacts or paths()["artifacts"]), args.command)
            print(f"exported {args.name} -> {out.relative_to(PROJECT_ROOT)}")
            return 0
        if args.what == "verify":
            stale = stale_rows(args.name)
            for s in stale:
                print(f"{s['file']}: {s['overrides']}: stored {s['stored']}, now {s['now']}")
            print(f"{args.name}: {len(stale)} sampled row(s) whose result key changed")
            return 1 if stale else 0
        if args.what == "restore":
            done = restore(args.name, Path(args.artifacts or paths()["artifacts"]))
            print(f"restored {len(done)} network file(s) of {args.name}")
            if args.runs is not None:
                done = restore_runs(args.name, Path(args.runs or paths()["multirun"]))
                cells = [p for p in done if p.suffix == ".parquet"]
                print(f"restored {len(cells)} cell result file(s) of {args.name}"
                      + "".join(f", {p.name}" for p in done if p.suffix == ".json"))
            return 0
        if args.what == "figures":
            import matplotlib

            matplotlib.use("Agg")
            return render_figures(args.check, args.only)
        return render_pages(PROJECT_ROOT, tables.RESULTS_DIR, args.check)
    except (ConfigError, ResultsError, pages.PageError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


def cli() -> None:
    sys.exit(main())


if __name__ == "__main__":
    cli()
