"""Plotting helpers of the notebooks: CAS names and colours (the paper's), the figure style,
saving figures and tables (PNG + PDF, CSV + Markdown), number formatting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from dac.core.config import project_path

ENCOUNTER_LABELS = ("1", "2", "3", "4", "5", "≥6")
ACTION_NAMES = ("SR", "WR", "MAINTAIN", "WL", "SL", "COC")

CAS_LABELS = {
    "nocas": "No CAS",
    "vicas_multi": "VICASMulti",
    "vicas_closest": "VICASClosest",
    "vicas_sum": "VICASSum",
    "corrected_sector": "CorrectedSector",
    "corrected_closest": "CorrectedClosest",
    "corrected_attention": "CorrectedAttention",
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
    "corrected_attention": "#00827f",
    "mvp": "#e69f00",
}
_EXTRA_COLORS = ("#8c564b", "#17becf", "#bcbd22", "#7f7f7f", "#ff7f0e", "#9467bd")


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
        base = default_label(label)
        if base in colors:            # the CASIM mode of a variant: its colour, own marker
            colors[label] = colors[base]
        elif cas in CAS_COLORS and cas not in used:
            colors[label] = CAS_COLORS[cas]
            used.add(cas)
        else:
            colors[label] = next(spare)
        colors.setdefault(base, colors[label])
    return colors


def is_casim_label(label: str) -> bool:
    """Whether a label (`dac.analysis.summary.add_labels`) is of the authors' simulator mode."""
    return "[CASIM" in str(label)


def default_label(label: str) -> str:
    """The label of the same CAS and variant in our simulator mode."""
    label = str(label)
    return label.replace(" [CASIM]", "").replace("[CASIM ", "[")


def casim_label(label: str) -> str:
    """The label of the same CAS and variant in the authors' simulator mode."""
    label = default_label(label)
    return label.replace(" [", " [CASIM ", 1) if " [" in label else f"{label} [CASIM]"


def mode_marker(label: str) -> str:
    """Plot marker: circles for our simulator mode, squares for the authors'."""
    return "s" if is_casim_label(label) else "o"


def skip(message: str) -> None:
    """Say that a figure or table is skipped (missing data); dac.report collects these."""
    print(f"[skip] {message}", flush=True)


def route_ticks(lo: float, hi: float) -> list[float]:
    """Ticks of a log route-length axis spanning [lo, hi]: 1.1-1.3 only on a narrow span
    (over a 2.5x span they would print on top of each other), and neither 1.5 nor 8 over a 6x
    span (the labels "8.0" and "10.0" overlap on a panel a few inches wide)."""
    fine = (1.0, 1.1, 1.2, 1.3, 1.5, 2, 3, 5, 8, 10, 20)
    coarse = (1.0, 1.5, 2, 3, 5, 8, 10, 20)
    wide = (1.0, 2, 3, 5, 10, 20)
    ticks = fine if hi <= 2.5 * lo else coarse if hi <= 6 * lo else wide
    return [t for t in ticks if lo <= t <= hi]


def setup_plots() -> None:
    """Seaborn's whitegrid look (matplotlib's bundled copy of the style, which spares the
    notebooks seaborn's slow import of scipy.stats) and print-friendly defaults."""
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

    figures = Path(project_path(figures))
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
    figures = Path(project_path(figures))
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


