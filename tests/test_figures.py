"""The figures rendered from the committed results (dac.analysis.figures, `python -m
dac.publish figures`), figure performance_vs_rate (dac.analysis.plotting) and the frontier
figure's panels (dac.analysis.pareto): the plotted numbers against the committed rows, one
colour per CAS with the mode by marker, the log NMAC axis, the check CI runs, a panel for
every rate."""

from __future__ import annotations

import shutil

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from dac import publish  # noqa: E402
from dac.analysis import figures, pareto, plotting  # noqa: E402
from dac.analysis import summary as analysis  # noqa: E402
from dac.core.config import PROJECT_ROOT  # noqa: E402

SMOKE = figures.REGISTRY["smoke/performance_vs_rate"]


def _lines(fig) -> dict[tuple, list]:
    """The drawn data lines of performance_vs_rate by (metric, cas, mode, label) (their gid)."""
    out = {}
    for ax in fig.axes:
        for line in ax.get_lines():
            if line.get_gid():
                out.setdefault(tuple(line.get_gid().split("|")), []).append(line)
    return out


def _two_modes() -> pd.DataFrame:
    """Rows of two CAS in both simulator modes, the corrected one's labels carrying its w_c
    (as the paper study's do: `[cas.w_c=0.05]` ours, `[CASIM cas.w_c=training]`)."""
    rows = []
    for casim in (False, True):
        for cas in ("vicas_multi", "corrected_closest"):
            for rate in (5.0, 20.0, 60.0):
                for seed in (0, 1, 2):
                    over = f"cas={cas} rate={rate:g} seed={seed}"
                    if cas == "corrected_closest":
                        over += f" cas.w_c={'training' if casim else 0.05}"
                    rows.append({"cas": cas, "rate": rate, "seed": seed,
                                 "casim_shared_sensor": casim, "overrides": over,
                                 "nmac_paper": rate * (2.0 if cas == "vicas_multi" else 0.1)
                                 * (1.5 if casim else 1.0) + 0.1 * seed,
                                 "route_len_norm": 1.0 + rate / 100})
    return analysis.add_labels(pd.DataFrame(rows), verbose=False)


@pytest.mark.parametrize("which", ["committed", "fresh"])
def test_the_plotted_csv_is_the_committed_rows_means(which, tmp_path):
    """The figure's CSV (the committed one, and one rendered now) has, per (cas, mode, rate),
    the committed airspace rows' mean, s.e. and mean -/+ s.e., computed here from the
    parquet with pandas alone."""
    rows = pd.read_parquet(PROJECT_ROOT / "results" / SMOKE.experiment / "airspace.parquet")
    flags = rows[["casim_shared_sensor", "casim_unwrapped_heading_error"]].astype(bool)
    casim = flags.any(axis=1) | (rows["casim_dest_scale"].fillna("fixed") != "fixed")
    rows = rows.assign(mode=np.where(casim, "casim", "default"))
    csv = PROJECT_ROOT / SMOKE.csv if which == "committed" else \
        figures.render("smoke/performance_vs_rate", tmp_path)[1]
    plotted = pd.read_csv(csv)
    for metric in ("nmac_paper", "route_len_norm"):
        want = rows.groupby(["cas", "mode", "rate"])[metric].agg(["mean", "std", "count"])
        want["se"] = want["std"] / np.sqrt(want["count"])
        got = plotted[(plotted["metric"] == metric) & (plotted["mode"] != "paper")]
        got = got.set_index(["cas", "mode", "rate"]).sort_index()
        assert list(got.index) == list(want.index)
        assert np.allclose(got["mean"], want["mean"], rtol=1e-12)
        assert np.allclose(got["se"], want["se"], rtol=1e-12)
        assert np.allclose(got["lo"], want["mean"] - want["se"], rtol=1e-12)
        assert np.allclose(got["hi"], want["mean"] + want["se"], rtol=1e-12)
        assert list(got["n"]) == list(want["count"])


def test_one_colour_per_cas_and_the_mode_by_marker_and_line_style():
    rows = _two_modes()
    assert {"CorrectedClosest [cas.w_c=0.05]",
            "CorrectedClosest [CASIM cas.w_c=training]"} <= set(rows["label"])
    fig, _ = plotting.performance_vs_rate(rows)
    lines = _lines(fig)
    for cas in ("vicas_multi", "corrected_closest"):
        mine = [ln for (m, c, _, _), ls in lines.items() if c == cas for ln in ls]
        assert len(mine) == 4                           # 2 panels x 2 modes
        assert {matplotlib.colors.to_hex(ln.get_color()) for ln in mine} == {
            plotting.cas_color(cas)}
        ours = [ln for (m, c, mode, _), ls in lines.items() if c == cas and mode == "default"
                for ln in ls]
        casim = [ln for (m, c, mode, _), ls in lines.items() if c == cas and mode == "casim"
                 for ln in ls]
        assert {ln.get_marker() for ln in ours} == {"o"}
        assert {ln.get_marker() for ln in casim} == {"s"}
        assert {ln.get_linestyle() for ln in ours} != {ln.get_linestyle() for ln in casim}
    assert plotting.cas_color("vicas_multi") != plotting.cas_color("corrected_closest")
    # the notebooks' palette keys on the CAS too: its two modes share the colour
    colors = plotting.palette(rows)
    assert colors["CorrectedClosest [cas.w_c=0.05]"] == colors[
        "CorrectedClosest [CASIM cas.w_c=training]"] == plotting.cas_color("corrected_closest")


def test_the_nmac_axis_is_log_with_plain_ticks():
    fig, points = plotting.performance_vs_rate(_two_modes())
    nmac, route = fig.axes[0], fig.axes[1]
    assert nmac.get_yscale() == "log" and route.get_yscale() == "log"
    assert "NMAC" in nmac.get_ylabel()
    fig.canvas.draw()
    labels = [t.get_text() for t in nmac.get_yticklabels() if t.get_text()]
    assert labels and all("10^" not in t and "$" not in t for t in labels), labels
    # the panels' lowest and highest NMAC means are both inside the axis
    lo, hi = nmac.get_ylim()
    pm = points[points["metric"] == "nmac_paper"]["mean"]
    assert lo <= pm.min() and pm.max() <= hi


def test_figures_check_passes_on_the_committed_figure_and_fails_after_a_hand_edit(tmp_path):
    assert publish.render_figures(check=True) == 0
    for name in figures.REGISTRY:      # a copy of the committed figures to edit
        s = figures.REGISTRY[name]
        for rel in (s.output, s.csv):
            (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(PROJECT_ROOT / rel, tmp_path / rel)
    assert publish.render_figures(check=True, root=tmp_path) == 0
    csv = tmp_path / SMOKE.csv
    text = csv.read_text()
    row = next(line for line in text.splitlines() if line.startswith("nmac_paper,nocas,default"))
    mean = row.split(",")[6]
    edited = row.replace(mean, f"{float(mean) + 0.01:.4f}", 1)
    csv.write_text(text.replace(row, edited, 1))
    assert publish.render_figures(check=True, root=tmp_path) == 1
    diffs = figures.check(root=None, dest=tmp_path)
    assert len(diffs) == 1 and "mean" in diffs[0] and "nocas" in diffs[0]
    csv.unlink()
    assert publish.render_figures(check=True, root=tmp_path) == 1


def test_figures_renders_atomically_and_names_the_valid_choices(tmp_path, capsys):
    png, csv = figures.render("smoke/performance_vs_rate", tmp_path)
    assert png == tmp_path / SMOKE.output and png.stat().st_size > 10_000
    assert csv.read_text().startswith("metric,cas,mode,label,rate,n,mean,se,lo,hi\n")
    assert sorted(p.name for p in png.parent.iterdir()) == [csv.name, png.name]  # no temp
    assert publish.main(["figures", "--only", "nope"]) == 2
    assert "smoke/performance_vs_rate" in capsys.readouterr().err


def _knobs(rates) -> pd.DataFrame:
    rows = []
    for cas in ("vicas_multi", "corrected_closest"):
        for rate in rates:
            for i, (route, nmac) in enumerate([(1.1, 2.0 * rate), (1.4, 0.5 * rate)]):
                rows.append({"mode": "default", "cas": cas, "rate": float(rate),
                             "knob": f"k={i}", "route_len_norm": route + rate / 200,
                             "route_len_norm_se": 0.01, "nmac_paper": nmac,
                             "nmac_paper_se": 0.1, "n": 3})
    return pd.DataFrame(rows)


def test_the_frontier_figure_has_a_panel_for_every_rate_rate_60_included():
    summary = _knobs((5, 20, 40, 60))
    fig = pareto.frontier_figure(summary, pareto.frontier(summary), defaults={})
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == [
        f"rate {r} flights / km²-h" for r in (5, 20, 40, 60)]
    assert all(ax.get_yscale() == "log" for ax in panels)
    # a rate only the tuned or the tuned-table rows have (as in the committed frontier run:
    # its grid's rate 60 not flown again, the tuned table's rate-60 rows kept) gets a panel
    grid = _knobs((5, 20, 40))
    only60 = _knobs((60,)).assign(rule="lowest NMAC with route <= reference")
    for extra in ({"tuned": only60}, {"tuned_table": only60}):
        fig = pareto.frontier_figure(grid, pareto.frontier(grid), {}, **extra)
        assert [ax.get_title() for ax in fig.axes if ax.get_title()][-1] == (
            "rate 60 flights / km²-h")


def test_the_log_nmac_axis_helper_rejects_a_bad_axis():
    from matplotlib.figure import Figure

    ax = Figure().subplots()
    ax.plot([1, 2], [0.5, 150])
    plotting.log_nmac_axis(ax)
    assert ax.get_yscale() == "log"
    with pytest.raises(ValueError, match="choose 'x' or 'y'"):
        plotting.log_nmac_axis(ax, "z")
