"""The figures the pages cite, rendered from the committed results (`results/<experiment>/`)
by `python -m dac.publish figures`; `--check` (CI) renders them again into a temporary folder
and compares the numbers they plot with the committed ones.

Each registered figure is written as a PNG at its output path (under docs/figures/) and,
beside it, a CSV of exactly the numbers it plots (for performance_vs_rate: per metric, CAS,
mode and rate the mean, s.e. and the drawn interval, and the paper's values). The check
compares the CSVs, not the PNG bytes (those differ between matplotlib versions).

    REGISTRY["smoke/performance_vs_rate"]   # FigureSpec(experiment, draw, output)
    render("smoke/performance_vs_rate")     # -> (png, csv) under the project root
    check()                                 # -> the differences found, [] when none
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from dac.analysis import budget, plotting, robustness, tables
from dac.analysis import summary as analysis
from dac.analysis.pages import PageError
from dac.core import paper
from dac.core.artifacts import atomic_write
from dac.core.config import PROJECT_ROOT

# a figure's numbers agree when every value matches to this relative tolerance (a
# re-render on another machine may sum in another order) and every text field is equal
RTOL = 1e-9


@dataclass(frozen=True)
class FigureSpec:
    """A registered figure: the committed experiment it is drawn from, its drawing function
    (experiment name, results root -> (figure, the plotted numbers)) and its PNG's path
    relative to the project root (the CSV lies beside it)."""
    experiment: str
    draw: Callable[[str, Path | None], tuple]
    output: str

    @property
    def csv(self) -> str:
        return str(Path(self.output).with_suffix(".csv"))


def performance_vs_rate(name: str, root: Path | None = None):
    """Figure performance_vs_rate of experiment `name`: its committed airspace rows (D_TV
    against No CAS added) and the paper's values (`plotting.performance_vs_rate`)."""
    rows = analysis.add_d_tv(tables.runs(name, "airspace", root=root))
    return plotting.performance_vs_rate(rows, paper.performance_wide())


def verdict_budget(name: str, root: Path | None = None):
    """Figure verdict_budget of verdict experiment `name`: per rate, each CAS's reported NMAC
    at its chosen setting against the route budget, from the committed rows
    (`tables.verdict_table`, `budget.figure_points`, `budget.draw`)."""
    table, paper_rows = tables.verdict_table(name, root)
    points = budget.figure_points(table, paper_rows)
    return budget.draw(points), points


def surveillance(name: str, root: Path | None = None):
    """Figure surveillance of surveillance experiment `name`: per verdict budget and rate,
    each CAS's NMAC against the surveillance level, one line per unequipped share
    (`tables.surveillance_rows`, `robustness.draw`)."""
    t = tables.surveillance_rows(name, root)
    cols = ["budget", "rate", "level", "unequipped", "cas", "mean", "lo", "hi"]
    return robustness.draw(t), t[cols]


# name -> figure; the paper study's is registered the same way once results/paper/ exists
# (its docs/figures/paper/ figures are still the notebooks' from an outputs folder)
REGISTRY: dict[str, FigureSpec] = {
    "smoke/performance_vs_rate": FigureSpec(
        "smoke", performance_vs_rate, "docs/figures/smoke/performance_vs_rate.png"),
    "verdict/verdict_budget": FigureSpec(
        "verdict", verdict_budget, "docs/figures/verdict/verdict_budget.png"),
}


def spec(name: str) -> FigureSpec:
    if name not in REGISTRY:
        raise PageError(f"no figure {name!r}; registered: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]


def render(name: str, dest: Path = PROJECT_ROOT, root: Path | None = None
           ) -> tuple[Path, Path]:
    """Draw figure `name` from the committed results under `root` (default results/) and
    write its PNG and CSV at its output path under `dest` (atomically). Returns both paths."""
    s = spec(name)
    plotting.setup_plots()
    try:
        fig, data = s.draw(s.experiment, root)
    except ValueError as err:
        raise PageError(f"figure {name!r} (experiment {s.experiment!r}): {err}") from err
    png, csv = Path(dest) / s.output, Path(dest) / s.csv
    with atomic_write(png) as tmp:
        fig.savefig(tmp, format="png")
    with atomic_write(csv) as tmp:
        data.to_csv(tmp, index=False)
    return png, csv


def compare(committed: Path, fresh: Path) -> list[str]:
    """How the CSV `committed` differs from `fresh` (a re-render): missing file, other
    columns or rows, a text field or a number (beyond RTOL); [] when they agree."""
    if not committed.exists():
        return [f"{committed}: missing (run `python -m dac.publish figures`)"]
    a, b = pd.read_csv(committed), pd.read_csv(fresh)
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        return [f"{committed}: columns {list(a.columns)} x {len(a)} rows, the results give "
                f"{list(b.columns)} x {len(b)} rows"]
    out = []
    for col in a.columns:
        x, y = a[col], b[col]
        if pd.api.types.is_numeric_dtype(x) and pd.api.types.is_numeric_dtype(y):
            same = np.isclose(x.to_numpy(float), y.to_numpy(float), rtol=RTOL, atol=0.0,
                              equal_nan=True)
        else:
            same = (x.astype(str) == y.astype(str)).to_numpy()
        for i in np.flatnonzero(~same)[:5]:
            out.append(f"{committed}: row {i + 2} ({', '.join(str(v) for v in a.iloc[i, :4])})"
                       f" {col}: committed {x.iloc[i]}, the results give {y.iloc[i]}")
    return out


def check(names=None, root: Path | None = None, dest: Path = PROJECT_ROOT) -> list[str]:
    """Render the figures `names` (default: every registered one) into a temporary folder
    and compare their CSVs with those under `dest`; a missing PNG counts too. Returns the
    differences, [] when every figure is what the committed results give."""
    out = []
    with tempfile.TemporaryDirectory(prefix="dac-figures-") as tmp:
        for name in names or sorted(REGISTRY):
            s = spec(name)
            _, fresh = render(name, Path(tmp), root)
            if not (Path(dest) / s.output).exists():
                out.append(f"{Path(dest) / s.output}: missing (run `python -m dac.publish "
                           "figures`)")
            out += compare(Path(dest) / s.csv, fresh)
    return out
