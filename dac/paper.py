"""The paper's own numbers, as tidy DataFrames to set beside ours.

Transcribed from the LaTeX source of Li, Egorov and Kochenderfer (ATM Seminar 2019): the
tables and the data of the pgfplots figures. Nothing here is used to tune anything; the
notebooks plot it next to the regenerated results. CAS keys are our config names
(`nocas`, `vicas_multi`, ...); `CAS_LABELS` gives the paper's names.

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

import numpy as np
import pandas as pd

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

# --- Table "performance" (tab:performance): (value, se) per rate 5, 10, 20, 40, 60 ---------
_NMAC = {
    "nocas": [(12.07, 0.82), (16.57, 0.40), (30.16, 0.39), (57.57, 0.82), (85.52, 0.85)],
    "vicas_multi": [(4.83, 0.08), (4.92, 0.25), (5.35, 0.17), (8.18, 2.74), (92.32, 6.36)],
    "vicas_closest": [(4.97, 0.21), (6.17, 0.15), (8.35, 0.22), (16.25, 0.30), (28.97, 0.57)],
    "corrected_sector": [(4.45, 0.24), (5.77, 0.26), (5.82, 0.11), (6.45, 0.10), (17.85, 0.72)],
    "corrected_closest": [(2.99, 0.07), (4.72, 0.14), (4.90, 0.34), (5.11, 0.12),
                          (17.42, 0.35)],
}
_ROUTE = {
    "nocas": [(1.0, np.nan)] * 5,
    "vicas_multi": [(1.109, 0.006), (1.113, 0.007), (1.214, 0.006), (3.088, 0.191),
                    (7.686, 0.601)],
    "vicas_closest": [(1.092, 0.003), (1.101, 0.009), (1.135, 0.001), (1.248, 0.004),
                      (1.303, 0.003)],
    "corrected_sector": [(1.095, 0.002), (1.114, 0.008), (1.181, 0.003), (1.419, 0.003),
                         (1.556, 0.008)],
    "corrected_closest": [(1.108, 0.003), (1.140, 0.008), (1.208, 0.006), (1.435, 0.003),
                          (1.623, 0.005)],
}
# printed x 1e-2
_DTV = {
    "vicas_multi": [(3.142, 0.107), (3.407, 0.091), (6.139, 0.063), (30.638, 0.034),
                    (41.389, 0.189)],
    "vicas_closest": [(1.106, 0.117), (1.660, 0.087), (2.756, 0.066), (5.749, 0.049),
                      (7.411, 0.086)],
    "corrected_sector": [(1.993, 0.129), (3.070, 0.113), (4.943, 0.064), (16.303, 0.080),
                         (16.383, 0.046)],
    "corrected_closest": [(2.416, 0.109), (2.923, 0.085), (5.933, 0.067), (21.064, 0.078),
                          (28.121, 0.074)],
}

# --- Table "NMAC severity" (tab:severe) ----------------------------------------------------
_SEVERITY = {
    "nocas": (0.1894, 0.0043),
    "vicas_multi": (0.3280, 0.0129),
    "vicas_closest": (0.2017, 0.0162),
    "corrected_sector": (0.1701, 0.0090),
    "corrected_closest": (0.2001, 0.0256),
}

# --- Figure "sensitivity": alert frequency vs number of intruders 1..8 ----------------------
_ALERTS = {
    "corrected_sector": [0.0881, 0.1668, 0.2289, 0.2716, 0.3247, 0.35, 0.3747, 0.4031],
    "corrected_closest": [0.0847, 0.1683, 0.2408, 0.291, 0.3409, 0.3682, 0.3974, 0.4257],
    "vicas_multi": [0.1588, 0.2926, 0.3948, 0.4768, 0.5522, 0.6126, 0.6479, 0.6853],
    "vicas_closest": [0.1652, 0.2152, 0.2595, 0.2882, 0.3172, 0.3404, 0.3584, 0.3788],
}

# --- Figure "resolve_nmac": P(NMAC) vs number of aircraft 2..7, (y, ey+) --------------------
_P_NMAC = {
    "corrected_sector": [(0.0005, 0.0005), (0.002, 0.001), (0.0038, 0.00158), (0.0062, 0.00228),
                         (0.016, 0.00307), (0.026, 0.00325)],
    "corrected_closest": [(0.0, 0.0), (0.0, 0.0), (0.001, 0.0007), (0.002, 0.001),
                          (0.006, 0.00173), (0.0115, 0.00246)],
    "vicas_multi": [(0.002, 0.001), (0.008, 0.00199), (0.0095, 0.00205), (0.0145, 0.00267),
                    (0.0215, 0.00324), (0.025, 0.00349)],
    "vicas_closest": [(0.003, 0.00122), (0.027, 0.00363), (0.136, 0.00767), (0.28775, 0.01018),
                      (0.482, 0.01127), (0.692, 0.01096)],
}

# --- Figure "veff": v_closing / v_cruise vs number of aircraft 2..7, (y, ey+) --------------
_V_CLOSING = {
    "corrected_sector": [(0.9376, 0.0066), (0.8740, 0.0092), (0.8372, 0.0103), (0.8219, 0.0106),
                         (0.8013, 0.0111), (0.7870, 0.0114)],
    "corrected_closest": [(0.9409, 0.0069), (0.8560, 0.0104), (0.7993, 0.0120),
                          (0.7562, 0.0130), (0.6973, 0.0142), (0.6748, 0.0146)],
    "vicas_multi": [(0.7853, 0.0127), (0.6704, 0.0149), (0.6152, 0.0157), (0.5616, 0.0163),
                    (0.5403, 0.0165), (0.5145, 0.0167)],
    "vicas_closest": [(0.7770, 0.0129), (0.7436, 0.0134), (0.7007, 0.0142), (0.6744, 0.0147),
                      (0.6792, 0.0145), (0.7259, 0.0136)],
}

# --- Figure "distribution": stacked bars, the cumulative top of bins 1..5 (>= 6 tops at 1) --
_ENCOUNTER_CUM = {
    5: {
        "nocas": [0.561053, 0.783429, 0.8720347, 0.9181094, 0.948829],
        "vicas_multi": [0.531042, 0.752013, 0.8424721, 0.8931682, 0.927122],
        "vicas_closest": [0.55409, 0.773693, 0.8609763, 0.908122, 0.941155],
        "corrected_sector": [0.550466, 0.7635, 0.8523232, 0.8998863, 0.9316222],
        "corrected_closest": [0.541919, 0.762009, 0.8478758, 0.8953579, 0.9295197],
    },
    40: {
        "nocas": [0.0812906, 0.1906046, 0.3193606, 0.4538886, 0.5843626],
        "vicas_multi": [0.0506228, 0.0751425, 0.1034045, 0.1348732, 0.1704685],
        "vicas_closest": [0.0776443, 0.1691425, 0.2759615, 0.3919585, 0.5102505],
        "corrected_sector": [0.0815799, 0.1501912, 0.2325994, 0.324061, 0.4216188],
        "corrected_closest": [0.0803869, 0.1394436, 0.2092375, 0.2875897, 0.3737218],
    },
}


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
PARETO_LINES = {
    20: [(1.0, 30.16), (1.135, 8.35), (1.181, 5.82), (1.208, 4.9)],
    40: [(1.0, 57.57), (1.248, 16.25), (1.435, 5.11), (3.088, 8.18)],
    60: [(1.0, 85.52), (1.303, 28.97), (1.556, 17.85), (1.623, 17.42), (7.686, 92.32)],
}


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
    from dac.config import compose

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
