"""Summarise `benchmarks/fidelity/casim_cells.py` rows: mode x CAS x rate beside the paper.

    python -m benchmarks.fidelity.casim_table outputs/casim/cells.csv [--tag base]
    python -m benchmarks.fidelity.casim_table outputs/multirun/paper  # a study's airspace parquet

Prints a Markdown table per tag: seeds, NMAC rate (the paper's definition, also counted in
CASIM's step order), route length, D_TV against No CAS (same tag, mode, rate and seed),
alert fraction and `alerts_dropped_frac`, mean ± s.e. over seeds; and for each cell of the
paper's table (NMAC, route, D_TV) whether ours is within 2 s.e. + 15 % of the paper's value
(`ok`), or outside (`OUT`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from dac.core import paper
from dac.sim import metrics

mean_se = metrics.mean_se

TOL_REL = 0.15   # the tolerance: 2 s.e. + 15 % of the paper's value


def tolerance_gap(mean: float, se: float, paper: float) -> float:
    """|mean - paper| minus the tolerance 2 s.e. + 15 % of the paper's value (a missing s.e.
    counts as 0): <= 0 is within tolerance ("ok"), > 0 outside it ("OUT")."""
    return abs(mean - paper) - (2 * (se if np.isfinite(se) else 0.0) + TOL_REL * abs(paper))


def with_d_tv(df: pd.DataFrame) -> pd.DataFrame:
    bins = list(metrics.ENCOUNTER_BINS)
    ref = df[df["cas"] == "nocas"].set_index(["tag", "mode", "rate", "seed"])
    d = []
    for r in df.itertuples():
        key = (r.tag, r.mode, r.rate, r.seed)
        if r.cas == "nocas" or key not in ref.index:
            d.append(np.nan)
            continue
        p = np.array([getattr(r, b) for b in bins], float)
        q = ref.loc[key, bins].to_numpy(float)
        d.append(metrics.total_variation(p / p.sum(), q / q.sum()))
    return df.assign(d_tv=d)


def read_cells(source) -> pd.DataFrame:
    """casim_cells.py's rows, or a results folder's airspace rows as such (tag "study", mode
    from the rows' casim_* flags; a corrected CAS's networks pooled with its seeds)."""
    if Path(source).is_dir():
        from dac.analysis import summary as analysis

        df = analysis.load_kind(source, "airspace", verbose=False)
        if "nmac_casim_order" not in df:
            df["nmac_casim_order"] = np.nan
        return df.assign(tag="study", mode=analysis.sim_mode(df))
    return pd.read_csv(source)


def fmt(m: float, se: float, dec: int) -> str:
    if not np.isfinite(m):
        return "-"
    return f"{m:.{dec}f}" + (f" ± {se:.{dec}f}" if np.isfinite(se) else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", help="casim_cells.py's CSV, or a folder of airspace parquet (a "
                    "study's: both simulator modes, the w_c selection runs left out)")
    ap.add_argument("--tag", action="append", default=[])
    args = ap.parse_args()
    df = with_d_tv(read_cells(args.csv))
    if args.tag:
        df = df[df["tag"].isin(args.tag)]
    print_tables(df)


def print_tables(df: pd.DataFrame) -> None:
    """One Markdown table per tag of `df` (rows with tag, mode, cas, rate, seed, metrics)."""
    ref = paper.performance_wide().set_index(["cas", "rate"])
    cols = ("nmac_paper", 2), ("nmac_casim_order", 2), ("route_len_norm", 3), ("d_tv", 3), \
        ("alert_frac", 3), ("alerts_dropped_frac", 3)
    for tag, t in df.groupby("tag", sort=False):
        print(f"\n### {tag}\n")
        head = ["mode", "CAS", "rate", "seeds", *(c for c, _ in cols), "paper NMAC / route / D_TV",
                "within 2 s.e. + 15% (NMAC / route / D_TV)"]
        print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
        for (mode, cas, rate), g in t.groupby(["mode", "cas", "rate"], sort=True):
            stats = {c: mean_se(g[c]) for c, _ in cols}
            cells = [fmt(*stats[c], dec) for c, dec in cols]
            key = (cas, int(rate))
            verdict, pvals = [], []
            for m in ("nmac_paper", "route_len_norm", "d_tv"):
                pv = ref.loc[key, m] if key in ref.index else np.nan
                pvals.append("-" if not np.isfinite(pv) else f"{pv:.3g}")
                mean, se = stats[m]
                if not np.isfinite(pv) or not np.isfinite(mean):
                    verdict.append("-")
                    continue
                verdict.append("ok" if tolerance_gap(mean, se, pv) <= 0 else "OUT")
            print(f"| {mode} | {cas} | {rate:g} | {g['seed'].nunique()} | " + " | ".join(cells)
                  + f" | {' / '.join(pvals)} | {' / '.join(verdict)} |")


if __name__ == "__main__":
    main()
