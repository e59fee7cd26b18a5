"""The paper's own numbers, as tidy DataFrames to set beside ours.

Transcribed from the LaTeX source of Li, Egorov and Kochenderfer (ATM Seminar 2019): the
tables and the data of the pgfplots figures, kept in `dac/core/paper_numbers.yaml`. Nothing here
is used to tune anything; the notebooks plot it next to the regenerated results. CAS keys
are our config names (`nocas`, `vicas_multi`, ...); `CAS_LABELS` gives the paper's names.

Units follow our result columns, so a notebook can join on them directly:
- `nmac_paper`: the paper's "NMAC / flight hour (x 1e-3)", i.e. NMAC pair-steps per
  aircraft-second x 1e3 (SPEC section 4), the number printed in the paper;
- `route_len_norm`: normalized route length (No CAS is 1.0 by definition, no error given);
- `d_tv`: total variation distance as a fraction; the paper prints it x 1e-2, so its
  3.142 is 0.03142 here. No CAS is the reference and has no row.

`*_se` is the paper's "+/-" (a standard error). For the stress-test plots it is the error
bar's upper half (`ey+`); the two halves differ in one cell only (CorrectedSector, N = 4:
+0.00158 / -0.001528).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import yaml

# paper's name of each CAS, in the order of its tables
CAS_LABELS = {
    "nocas": "No CAS",
    "vicas_multi": "VICASMulti",
    "vicas_closest": "VICASClosest",
    "corrected_sector": "CorrectedSector",
    "corrected_closest": "CorrectedClosest",
}
CAS_ORDER = tuple(CAS_LABELS)
RATES = (5, 10, 20, 40, 60)          # take-off rates, flights / km^2 / h
N_AIRCRAFT = (2, 3, 4, 5, 6, 7)       # stress test
N_INTRUDERS = (1, 2, 3, 4, 5, 6, 7, 8)  # alert frequency
ENCOUNTER_BINS = ("enc_1", "enc_2", "enc_3", "enc_4", "enc_5", "enc_6plus")

# the transcribed numbers: dac/core/paper_numbers.yaml (package data), read once
_NUMBERS = yaml.safe_load((Path(__file__).with_name("paper_numbers.yaml")).read_text())


def _cells(data: dict) -> dict:
    """{cas: [(value, se), ...]} with a missing se (YAML null) as NaN."""
    return {c: [(v, np.nan if se is None else se) for v, se in cells]
            for c, cells in data.items()}


_NMAC = _cells(_NUMBERS["performance"]["nmac_paper"])
_ROUTE = _cells(_NUMBERS["performance"]["route_len_norm"])
_DTV = _cells(_NUMBERS["performance"]["d_tv_x1e-2"])          # printed x 1e-2
_SEVERITY = {c: tuple(v) for c, v in _NUMBERS["severity"].items()}
_ALERTS = _NUMBERS["alert_frequency"]
_P_NMAC = _cells(_NUMBERS["p_nmac"])
_V_CLOSING = _cells(_NUMBERS["v_closing_ratio"])
_ENCOUNTER_CUM = _NUMBERS["encounter_cumulative"]


def _rows_by_rate(data: dict, metric: str, scale: float = 1.0) -> list[dict]:
    return [{"metric": metric, "cas": cas, "rate": rate, "value": v * scale, "se": se * scale}
            for cas, cells in data.items() for rate, (v, se) in zip(RATES, cells, strict=True)]


def performance() -> pd.DataFrame:
    """Table "performance", long: metric (nmac_paper | route_len_norm | d_tv), cas, rate,
    value, se."""
    rows = (_rows_by_rate(_NMAC, "nmac_paper") + _rows_by_rate(_ROUTE, "route_len_norm")
            + _rows_by_rate(_DTV, "d_tv", 1e-2))
    df = pd.DataFrame(rows)
    df["rate"] = df["rate"].astype(int)
    return df


def performance_wide() -> pd.DataFrame:
    """Table "performance", one row per (cas, rate): `<metric>` and `<metric>_se` columns."""
    long = performance()
    wide = long.pivot_table(index=["cas", "rate"], columns="metric", values=["value", "se"],
                            dropna=False)
    out = pd.DataFrame(index=wide.index)
    for m in ("nmac_paper", "route_len_norm", "d_tv"):
        out[m] = wide[("value", m)]
        out[f"{m}_se"] = wide[("se", m)]
    return out.reset_index()


def pareto(rates=(20, 40, 60)) -> pd.DataFrame:
    """Points of figure "pareto_takeoffrates" (the table's NMAC rate and route length at
    `rates`), with `on_frontier` marking the points on the drawn Pareto frontier."""
    df = performance_wide()
    df = df[df["rate"].isin(rates)][["cas", "rate", "route_len_norm", "nmac_paper"]].copy()
    df["on_frontier"] = False
    for _, g in df.groupby("rate"):
        g = g.sort_values(["route_len_norm", "nmac_paper"])
        best = np.inf
        for idx, row in g.iterrows():
            if row["nmac_paper"] < best:
                df.loc[idx, "on_frontier"] = True
                best = row["nmac_paper"]
    return df.reset_index(drop=True)


# The frontier lines exactly as drawn in the paper's figure (route length, NMAC rate). The
# rate-60 line also runs on to VICASMulti's dominated point, the rate-40 one likewise.
PARETO_LINES = {r: [tuple(p) for p in line] for r, line in _NUMBERS["pareto_lines"].items()}


def severity() -> pd.DataFrame:
    """Table "NMAC severity": cas, severity, severity_se."""
    return pd.DataFrame([{"cas": c, "severity": v, "severity_se": se}
                         for c, (v, se) in _SEVERITY.items()])


def alerts() -> pd.DataFrame:
    """Figure "sensitivity": cas, n_intruders, alert_freq."""
    return pd.DataFrame([{"cas": c, "n_intruders": k, "alert_freq": f}
                         for c, fs in _ALERTS.items()
                         for k, f in zip(N_INTRUDERS, fs, strict=True)])


def stress() -> pd.DataFrame:
    """Figures "resolve_nmac" and "veff": cas, n_aircraft, p_nmac, p_nmac_se,
    v_closing_ratio, v_closing_ratio_se."""
    rows = []
    for c in _P_NMAC:
        for n, (p, pse), (v, vse) in zip(N_AIRCRAFT, _P_NMAC[c], _V_CLOSING[c], strict=True):
            rows.append({"cas": c, "n_aircraft": n, "p_nmac": p, "p_nmac_se": pse,
                         "v_closing_ratio": v, "v_closing_ratio_se": vse})
    return pd.DataFrame(rows)


def encounter_distribution() -> pd.DataFrame:
    """Figure "distribution" (rates 5 and 40), long: rate, cas, bin (enc_1..enc_6plus),
    fraction. Read off the stacked bars (differences of their cumulative tops)."""
    rows = []
    for rate, by_cas in _ENCOUNTER_CUM.items():
        for c, cum in by_cas.items():
            tops = np.array([*cum, 1.0])
            fracs = np.diff(np.concatenate([[0.0], tops]))
            rows += [{"rate": rate, "cas": c, "bin": b, "fraction": float(f)}
                     for b, f in zip(ENCOUNTER_BINS, fracs, strict=True)]
    return pd.DataFrame(rows)


def encounter_distribution_wide() -> pd.DataFrame:
    """As `encounter_distribution`, one row per (rate, cas) with enc_* columns."""
    long = encounter_distribution()
    wide = long.pivot(index=["rate", "cas"], columns="bin", values="fraction")
    return wide[list(ENCOUNTER_BINS)].reset_index()


def comparison_caveat(df: pd.DataFrame) -> str:
    """A one-line caveat (markdown) where our rows were made with less than the paper's
    settings (shorter airspace runs, fewer stress episodes or alert samples, a coarser
    table than conf's default), so their numbers beside the paper's are not like for like;
    "" where none applies. The paper's settings are conf's defaults."""
    from dac.core.config import compose

    ref = {"airspace": compose(["sim=airspace"]), "stress": compose(["sim=stress"]),
           "alerts": compose(["sim=alerts"])}
    reasons = []
    checks = (("duration_s", "airspace", "duration_s", "airspace runs of {v:g} s (the paper's: "
               "{d:g} s)"),
              ("episodes", "stress", "episodes", "{v:g} stress episodes per cell (the paper's: "
               "{d:g})"),
              ("samples", "alerts", "samples", "{v:g} alert samples (the paper's: {d:g})"))
    for col, sim, key, text in checks:
        if col in df and df[col].notna().any():
            v, d = float(df[col].min()), float(ref[sim].sim[key])
            if v < d:
                reasons.append(text.format(v=v, d=d))
    mdp = str(ref["airspace"].mdp.name)
    if "choice_mdp" in df:
        other = sorted(set(df["choice_mdp"].dropna().astype(str)) - {mdp})
        if other:
            reasons.append(f"the {', '.join(other)} table (the paper's: {mdp})")
    if not reasons:
        return ""
    return ("**Caveat: not like for like.** These results were made with " + "; ".join(reasons)
            + ": read the paper's numbers beside them as a reference, not as a check.")
