"""Plotting helpers of the notebooks: CAS names and colours (the paper's), the figure style,
saving figures and tables (PNG + PDF, CSV + Markdown), number formatting."""

from __future__ import annotations

import zlib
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
    "corrected_closest_airspace": "CorrectedClosest (airspace-trained)",
    "corrected_attention_airspace": "CorrectedAttention (airspace-trained)",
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
    "corrected_closest_airspace": "#9b1d5a",
    "corrected_attention_airspace": "#004d4a",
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


def cas_color(cas: str) -> str:
    """The colour of a CAS in every figure of the project: the paper's for its CAS, a spare
    colour fixed by the name (not by what else is drawn) for any other."""
    cas = str(cas)
    if cas in CAS_COLORS:
        return CAS_COLORS[cas]
    return _EXTRA_COLORS[zlib.crc32(cas.encode()) % len(_EXTRA_COLORS)]


def palette(df: pd.DataFrame) -> dict[str, str]:
    """Colour per `label`: the CAS's colour (`cas_color`) for every label of a CAS that has
    one variant per simulator mode (so a CAS and its CASIM mode share it, whatever variant
    text their labels carry); where a CAS has several variants in one mode, the first has its
    colour, further ones spare colours, and a CASIM label takes its variant's colour."""
    colors, spare = {}, iter(_EXTRA_COLORS * 4)
    pairs = ordered(df)
    for cas in dict.fromkeys(c for c, _ in pairs):
        labels = [lab for c, lab in pairs if c == cas]
        ours = [lab for lab in labels if not is_casim_label(lab)]
        casim = [lab for lab in labels if is_casim_label(lab)]
        if len(ours) <= 1 and len(casim) <= 1:
            for lab in labels:
                colors[lab] = cas_color(cas)
                colors.setdefault(default_label(lab), colors[lab])
            continue
        for i, lab in enumerate(ours):
            colors[lab] = cas_color(cas) if i == 0 else next(spare)
        for i, lab in enumerate(casim):
            base = default_label(lab)
            colors[lab] = colors.get(base) or (cas_color(cas) if i == 0 and not ours
                                               else next(spare))
            colors.setdefault(base, colors[lab])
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


# the simulator modes of the figures: (marker, line style, legend text); the paper's values
# are drawn dashed with hollow circles
MODE_STYLES = {"default": ("o", "-", "ours"), "casim": ("s", ":", "ours, CASIM mode")}
# further variants of one CAS in one mode (several labels) get the next marker of their mode
_FURTHER_MARKERS = {"default": ("^", "v", "D", "<", ">"), "casim": ("P", "X", "p", "h", "*")}
# the panels of performance_vs_rate: value column -> (axis label, scale)
PERFORMANCE_PANELS = {"nmac_paper": ("NMAC / flight hour (×10⁻³)", 1.0),
                      "route_len_norm": ("Normalized route length", 1.0),
                      "d_tv": ("D_TV vs No CAS (×10⁻²)", 100.0)}


def mode_of(df: pd.DataFrame) -> pd.Series:
    """Per row: its simulator mode ("default" or "casim"): the `mode` column where there is
    one (`dac.analysis.summary.add_labels`), else read from the label."""
    if "mode" in df:
        return df["mode"].astype(str)
    if "label" in df:
        return df["label"].map(lambda lab: "casim" if is_casim_label(lab) else "default")
    return pd.Series("default", index=df.index)


def performance_points(rows: pd.DataFrame, reference: pd.DataFrame | None = None
                       ) -> pd.DataFrame:
    """The numbers figure performance_vs_rate plots, one row per (metric, cas, mode, label,
    rate): ours as the mean over the rows of the cell (`n` runs: seeds, networks) with
    lo/hi = mean -/+ s.e. (the error bars; NaN s.e. for a single run), the paper's
    (`reference`, `dac.core.paper.performance_wide()` rows; mode "paper") for the CAS drawn.
    Values in the panel's scale (D_TV x 100)."""
    from dac.sim.metrics import mean_se

    missing = [c for c in ("cas", "rate") if c not in rows]
    if missing:
        raise ValueError(f"performance_vs_rate: the rows lack column(s) {missing}")
    rows = rows.assign(_mode=mode_of(rows),
                       _label=rows["label"] if "label" in rows else rows["cas"].map(cas_label))
    out = []
    for metric, (_, scale) in PERFORMANCE_PANELS.items():
        if metric not in rows or rows[metric].notna().sum() == 0:
            continue
        for (cas, mode, label, rate), g in rows.groupby(["cas", "_mode", "_label", "rate"]):
            if metric == "d_tv" and cas == "nocas":
                continue
            mean, se = mean_se(g[metric])
            if not np.isfinite(mean):
                continue
            out.append({"metric": metric, "cas": cas, "mode": mode, "label": label,
                        "rate": float(rate), "n": int(g[metric].notna().sum()),
                        "mean": mean * scale, "se": se * scale,
                        "lo": (mean - se) * scale, "hi": (mean + se) * scale})
        if reference is not None:
            ref = reference[reference["cas"].isin(set(rows["cas"]))]
            for r in ref.itertuples():
                v = getattr(r, metric)
                if metric == "d_tv" and r.cas == "nocas" or not np.isfinite(v):
                    continue
                out.append({"metric": metric, "cas": r.cas, "mode": "paper",
                            "label": f"{cas_label(r.cas)} (paper)", "rate": float(r.rate),
                            "n": np.nan, "mean": v * scale, "se": np.nan, "lo": np.nan,
                            "hi": np.nan})
    cols = ["metric", "cas", "mode", "label", "rate", "n", "mean", "se", "lo", "hi"]
    df = pd.DataFrame(out, columns=cols).astype({"n": "Int64"})
    order = {m: i for i, m in enumerate(PERFORMANCE_PANELS)}
    modes = {"default": 0, "casim": 1, "paper": 2}
    return df.assign(_m=df["metric"].map(order), _c=df["cas"].map(cas_sort_key),
                     _o=df["mode"].map(lambda m: modes.get(m, 3))).sort_values(
        ["_m", "_c", "_o", "label", "rate"]).drop(columns=["_m", "_c", "_o"]).reset_index(
        drop=True)


def performance_vs_rate(rows: pd.DataFrame, reference: pd.DataFrame | None = None):
    """Figure performance_vs_rate: NMAC rate (log axis), route length (log) and, where the
    rows have `d_tv`, D_TV against the take-off rate. One colour per CAS (`cas_color`), the
    mode by marker and line style (`MODE_STYLES`: ours circles and solid, CASIM squares and
    dotted), ± s.e. bars; the paper's values (`reference`) dashed with hollow circles.
    Returns (figure, the plotted numbers: `performance_points`). Each drawn line's gid is
    "<metric>|<cas>|<mode>|<label>"."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    points = performance_points(rows, reference)
    if points.empty:
        raise ValueError("performance_vs_rate: no finite nmac_paper, route_len_norm or d_tv "
                         "value in the rows")
    panels = [m for m in PERFORMANCE_PANELS if (points["metric"] == m).any()]
    fig = Figure(figsize=(5 * len(panels), 4.2))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    markers = {}
    for (cas, mode), g in points[points["mode"] != "paper"].groupby(["cas", "mode"]):
        if mode not in MODE_STYLES:
            raise ValueError(f"performance_vs_rate: mode {mode!r} of {cas}; the modes are "
                             f"{', '.join(MODE_STYLES)}")
        pool = (MODE_STYLES[mode][0], *_FURTHER_MARKERS[mode])
        for i, label in enumerate(sorted(g["label"].unique())):
            markers[(cas, mode, label)] = pool[i % len(pool)]
    for ax, metric in zip(axes, panels, strict=True):
        pm = points[points["metric"] == metric]
        for (cas, mode, label), g in pm.groupby(["cas", "mode", "label"], sort=False):
            g = g.sort_values("rate")
            color = cas_color(cas)
            if mode == "paper":
                (line,) = ax.plot(g["rate"], g["mean"], ls="--", marker="o", mfc="white",
                                  color=color, lw=1.2, alpha=0.9)
            else:
                ls = MODE_STYLES[mode][1]
                err = (g["mean"] - g["lo"]).fillna(0.0)
                c = ax.errorbar(g["rate"], g["mean"], yerr=err, color=color, lw=2,
                                marker=markers[(cas, mode, label)], ls=ls, capsize=3,
                                label=label)
                line = c.lines[0]
            line.set_gid(f"{metric}|{cas}|{mode}|{label}")
        ax.set_xlabel("Take-off rate (flights / km²-h)")
        ax.set_ylabel(PERFORMANCE_PANELS[metric][0])
        ax.set_xticks(sorted(points["rate"].unique()))
        ax.xaxis.set_major_formatter(_plain_formatter())
        if metric == "nmac_paper":
            log_nmac_axis(ax)
        elif metric == "route_len_norm":
            log_route_axis(ax)
    handles, labels = axes[0].get_legend_handles_labels()
    drawn = set(points["mode"])
    for mode, (marker, ls, text) in MODE_STYLES.items():
        if mode in drawn:
            handles.append(Line2D([], [], color="grey", marker=marker, ls=ls, lw=2))
            labels.append(f"{text} (± s.e.)")
    if "paper" in drawn:
        handles.append(Line2D([], [], color="grey", marker="o", mfc="white", ls="--", lw=1.2))
        labels.append("paper")
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Airspace simulations: performance vs take-off rate")
    fig.tight_layout()
    return fig, points


def _plain_formatter():
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda v, _: f"{v:g}")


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


# ticks of a log NMAC axis (NMAC / flight hour x 10^-3)
NMAC_TICKS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 3, 5, 10, 20, 30, 50, 100, 200, 500,
              1000, 2000, 5000)


def log_nmac_axis(ax, axis: str = "y") -> None:
    """Make `ax`'s `axis` ("x" or "y") a log NMAC axis: ticks at NMAC_TICKS within its
    current limits (call it once the data are drawn), printed plainly (0.5, 2, 150), no minor
    labels; where fewer than two of those ticks fall in the limits, matplotlib's log ticks."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    if axis not in ("x", "y"):
        raise ValueError(f"log_nmac_axis: axis {axis!r}; choose 'x' or 'y'")
    getattr(ax, f"set_{axis}scale")("log", nonpositive="clip")
    lo, hi = getattr(ax, f"get_{axis}lim")()
    ticks = [v for v in NMAC_TICKS if lo <= v <= hi]
    target = ax.yaxis if axis == "y" else ax.xaxis
    target.set_major_locator(FixedLocator(ticks) if len(ticks) >= 2
                             else LogLocator(subs=(1.0, 2.0, 5.0)))
    target.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_formatter(NullFormatter())


def log_route_axis(ax, axis: str = "y", lo: float | None = None,
                   hi: float | None = None) -> None:
    """Make `ax`'s `axis` a log route-length axis with `route_ticks` (limits `lo`, `hi` where
    given, else the current ones)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    if axis not in ("x", "y"):
        raise ValueError(f"log_route_axis: axis {axis!r}; choose 'x' or 'y'")
    getattr(ax, f"set_{axis}scale")("log")
    if lo is not None and hi is not None:
        getattr(ax, f"set_{axis}lim")(lo, hi)
    lo, hi = getattr(ax, f"get_{axis}lim")()
    target = ax.yaxis if axis == "y" else ax.xaxis
    target.set_major_locator(FixedLocator(route_ticks(lo, hi) or [lo, hi]))
    target.set_major_formatter(ScalarFormatter())
    target.set_minor_formatter(NullFormatter())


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


