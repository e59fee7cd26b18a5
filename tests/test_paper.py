"""dac.core.paper: the paper's numbers are typed and tidy, and agree with the LaTeX source.

The comparison with the source parses ../shared/paper/paper.tex (beside the repository)
when it is there, and is skipped otherwise.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dac.core import paper

TEX = Path(__file__).resolve().parents[1].parent / "shared" / "paper" / "paper.tex"
LABEL_TO_CAS = {v.lower(): k for k, v in paper.CAS_LABELS.items()}


@pytest.fixture(scope="module")
def tex() -> str:
    if not TEX.exists():
        pytest.skip(f"paper source not found at {TEX}")
    return TEX.read_text()


def _between(text: str, start: str, end: str) -> str:
    i = text.index(start)
    return text[i:text.index(end, i)]


# ---------------------------------------------------------------- shapes and types --------

def test_performance_is_tidy_and_typed():
    df = paper.performance()
    assert list(df.columns) == ["metric", "cas", "rate", "value", "se"]
    assert set(df["metric"]) == {"nmac_paper", "route_len_norm", "d_tv"}
    assert df["rate"].dtype.kind == "i" and df["value"].dtype.kind == "f"
    assert set(df["rate"]) == set(paper.RATES)
    # 5 CAS x 5 rates for NMAC and route length; No CAS is D_TV's reference (no row)
    assert df.groupby("metric").size().to_dict() == {"nmac_paper": 25, "route_len_norm": 25,
                                                      "d_tv": 20}
    assert not df.duplicated(["metric", "cas", "rate"]).any()


def test_performance_spot_values():
    w = paper.performance_wide().set_index(["cas", "rate"])
    assert w.loc[("nocas", 5), "nmac_paper"] == 12.07
    assert w.loc[("nocas", 5), "nmac_paper_se"] == 0.82
    assert w.loc[("corrected_closest", 40), "nmac_paper"] == 5.11
    assert w.loc[("vicas_multi", 60), "route_len_norm"] == 7.686
    assert w.loc[("vicas_multi", 60), "route_len_norm_se"] == 0.601
    assert w.loc[("nocas", 20), "route_len_norm"] == 1.0
    assert np.isnan(w.loc[("nocas", 20), "route_len_norm_se"])
    # D_TV is a fraction here (the paper prints it x 1e-2)
    assert w.loc[("vicas_multi", 5), "d_tv"] == pytest.approx(0.03142)
    assert w.loc[("corrected_closest", 60), "d_tv_se"] == pytest.approx(0.00074)
    assert np.isnan(w.loc[("nocas", 40), "d_tv"])


def test_encounter_distribution_sums_to_one():
    w = paper.encounter_distribution_wide()
    assert set(w["rate"]) == {5, 40} and len(w) == 10
    np.testing.assert_allclose(w[list(paper.ENCOUNTER_BINS)].sum(axis=1), 1.0, atol=1e-6)
    assert (w[list(paper.ENCOUNTER_BINS)] >= 0).all().all()
    row = w.set_index(["rate", "cas"]).loc[(5, "nocas")]
    assert row["enc_1"] == pytest.approx(0.561053)
    assert row["enc_2"] == pytest.approx(0.783429 - 0.561053)


def test_pareto_frontier_points():
    p = paper.pareto()
    assert set(p["rate"]) == {20, 40, 60} and len(p) == 15
    front = p[p["on_frontier"]]
    # No CAS (route length 1) is always on the frontier; VICASMulti at 60 never is
    assert set(front[front["cas"] == "nocas"]["rate"]) == {20, 40, 60}
    assert not ((front["cas"] == "vicas_multi") & (front["rate"] == 60)).any()
    # every point the paper draws on a frontier line is a table point at that rate
    for rate, pts in paper.PARETO_LINES.items():
        g = p[p["rate"] == rate]
        for x, y in pts:
            assert ((g["route_len_norm"] == x) & (g["nmac_paper"] == y)).any(), (rate, x, y)


def test_other_frames():
    s = paper.severity()
    assert list(s["cas"]) == list(paper.CAS_ORDER)
    assert s.set_index("cas").loc["corrected_sector", "severity"] == 0.1701
    a = paper.alerts()
    assert len(a) == 4 * 8 and a["n_intruders"].dtype.kind == "i"
    st = paper.stress()
    assert len(st) == 4 * 6
    assert st.set_index(["cas", "n_aircraft"]).loc[("vicas_closest", 7), "p_nmac"] == 0.692
    for frame in (s, a, st, paper.performance(), paper.encounter_distribution()):
        assert isinstance(frame, pd.DataFrame)
        assert set(frame["cas"]) <= set(paper.CAS_ORDER)


# ---------------------------------------------------------------- against the source -----

def _pm(cell: str) -> tuple[float, float]:
    cell = re.sub(r"\\textbf\{([^}]*)\}", r"\1", cell).strip()
    v, se = cell.split("$\\pm$")
    return float(v), float(se)


def test_performance_table_matches_source(tex):
    body = _between(tex, r"\begin{table*}[t]",
                    r"\end{table*}")
    rows = re.findall(r"&\s*(No CAS|VICASMulti|VICASClosest|CorrectedSector|CorrectedClosest)"
                      r"\s*&([^\n]*?)\\\\", body)
    assert len(rows) == 14  # 5 NMAC + 5 route length + 4 D_TV rows (No CAS (ref) has none)
    metrics = ["nmac_paper"] * 5 + ["route_len_norm"] * 5 + ["d_tv"] * 4
    long = paper.performance().set_index(["metric", "cas", "rate"])
    for metric, (label, cells) in zip(metrics, rows, strict=True):
        cas = LABEL_TO_CAS[label.lower()]
        cells = [c for c in cells.split("&")]
        assert len(cells) == 5
        scale = 1e-2 if metric == "d_tv" else 1.0
        for rate, cell in zip(paper.RATES, cells, strict=True):
            got = long.loc[(metric, cas, rate)]
            if "pm" in cell:
                v, se = _pm(cell)
                assert got["value"] == pytest.approx(v * scale), (metric, cas, rate)
                assert got["se"] == pytest.approx(se * scale), (metric, cas, rate)
            else:
                assert got["value"] == float(cell), (metric, cas, rate)


def test_severity_table_matches_source(tex):
    body = _between(tex, r"\begin{tabular}{lr}", r"\end{tabular}")
    rows = [re.match(r"\s*(?:\\midrule|\\hdashline)?\s*([A-Za-z ]+?)\s*&(.*)", r, flags=re.S)
            for r in body.split("\\\\")]
    rows = [m.groups() for m in rows if m and m.group(1).lower() in LABEL_TO_CAS]
    assert len(rows) == 5
    s = paper.severity().set_index("cas")
    for label, cell in rows:
        v, se = _pm(cell)
        cas = LABEL_TO_CAS[label.lower()]
        assert (s.loc[cas, "severity"], s.loc[cas, "severity_se"]) == (v, se)


def _plots(block: str):
    """(legend entry, text of the plot) for every \\addplot ... \\addlegendentry{...}."""
    return re.findall(r"\\addplot\+(.*?)\\addlegendentry\{([^}]*)\}", block, flags=re.S)


def test_alert_figure_matches_source(tex):
    block = _between(tex, r"ylabel = {Alert Frequency}", r"\end{axis}")
    plots = _plots(block)
    assert len(plots) == 4
    a = paper.alerts().set_index(["cas", "n_intruders"])["alert_freq"]
    for text, label in plots:
        pts = re.findall(r"\(([\d.]+),\s*([\d.]+)\)", text)
        assert len(pts) == 8
        for x, y in pts:
            assert a.loc[(LABEL_TO_CAS[label.lower()], int(float(x)))] == float(y)


@pytest.mark.parametrize("ylabel,column", [("Probability of NMAC", "p_nmac"),
                                           ("$v_\\text{closing}/v_\\text{cruise}$",
                                            "v_closing_ratio")])
def test_stress_figures_match_source(tex, ylabel, column):
    block = _between(tex, f"ylabel = {{{ylabel}", r"\end{axis}")
    plots = _plots(block)
    assert len(plots) == 4
    st = paper.stress().set_index(["cas", "n_aircraft"])
    for text, label in plots:
        data = text.split("ey-", 1)[1]
        lines = [ln.split() for ln in data.splitlines() if ln.strip()[:1].isdigit()]
        assert len(lines) == 6
        for x, y, _, _, eyp, _ in lines:
            cell = st.loc[(LABEL_TO_CAS[label.lower()], int(float(x)))]
            assert cell[column] == pytest.approx(float(y))
            assert cell[f"{column}_se"] == pytest.approx(float(eyp))


def test_encounter_figure_matches_source(tex):
    block = _between(tex, r"\begin{groupplot}", r"\end{groupplot}")
    panels = block.split(r"\nextgroupplot")[1:]
    assert len(panels) == 2
    w = paper.encounter_distribution_wide().set_index(["rate", "cas"])
    for rate, panel in zip((5, 40), panels, strict=True):
        assert f"Take-off Rate = {rate} " in panel
        rects = re.findall(r"\\draw\[fill=color(\d),draw=black\] \(axis cs:([-\d.]+),([\d.]+)\)"
                           r" rectangle \(axis cs:([-\d.]+),([\d.]+)\)", panel)
        assert len(rects) == 30
        for color, x0, y0, _, y1 in rects:
            cas = paper.CAS_ORDER[round(float(x0) + 0.25)]  # bars in table order
            frac = w.loc[(rate, cas), paper.ENCOUNTER_BINS[int(color)]]
            assert frac == pytest.approx(float(y1) - float(y0), abs=1e-6), (rate, cas, color)


def test_pareto_figure_matches_source(tex):
    block = _between(tex, r"xlabel = {Normalized Route Length}", r"\end{axis}")
    pts = {(float(x), float(y)) for x, y in re.findall(r"\(([\d.]+),\s*([\d.]+)\)", block)}
    p = paper.pareto()
    table_pts = set(zip(p["route_len_norm"], p["nmac_paper"], strict=True))
    assert pts == table_pts  # the figure plots exactly the table's points at rates 20/40/60
    lines = re.findall(r"\\addplot\+ \[mark = \{none\}.*?coordinates \{(.*?)\};"
                       r"\s*\\addlegendentry\{Take-off Rate = (\d+)\}", block, flags=re.S)
    assert len(lines) == 3
    for coords, rate in lines:
        got = [(float(x), float(y)) for x, y in re.findall(r"\(([\d.]+),\s*([\d.]+)\)", coords)]
        assert got == paper.PARETO_LINES[int(rate)]


def test_comparison_caveat_names_what_differs_from_the_papers_settings():
    import pandas as pd

    from dac.core.paper import comparison_caveat

    full = pd.DataFrame({"duration_s": [5000.0, 5000.0], "choice_mdp": ["mid3", "mid3"]})
    assert comparison_caveat(full) == ""
    short = full.assign(duration_s=[300.0, 5000.0])
    assert "airspace runs of 300 s (the paper's: 5000 s)" in comparison_caveat(short)
    coarse = full.assign(choice_mdp=["small", "mid3"])
    assert "the small table (the paper's: mid3)" in comparison_caveat(coarse)
    stress = pd.DataFrame({"episodes": [200, 200]})
    assert "200 stress episodes per cell (the paper's: 2000)" in comparison_caveat(stress)
