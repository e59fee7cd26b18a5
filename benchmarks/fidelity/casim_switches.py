"""The corrected CAS in the CASIM mode under each of issue 18's switches, alone and together.

    python -m benchmarks.fidelity.casim_switches run --cas corrected_closest --wc 0.02 --sweep \
        casim18
    python -m benchmarks.fidelity.casim_switches table --sweep casim18

`run` launches one `dac.run` multirun per combination (joblib launcher, one job: the cores
are shared) into `<paths.multirun>/<sweep>/<cas>_<combination>`, plus No CAS once (for D_TV)
into `<sweep>/nocas`; every cell is the CASIM mode (shared sensor, unwrapped heading error).
Combinations: `base` (destination inputs / 10 km, the held-out weight `--wc`), `route`
(sim.casim.dest_scale=route), `training` (cas.w_c=training), `both`, `sum`
(correction.target=sum networks, flown at `--wc`) and `all` (the three switches together).
Trailing arguments after `--` are Hydra overrides for every cell (e.g.
`sim.duration_s=2500`). A rerun skips the complete cells. `table` prints
`benchmarks.fidelity.casim_table`'s table per combination (tag), with the paper's tolerance check
(2 s.e. + 15 %); `--compact`: one rate x combination table per CAS and metric.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd

CASIM = ["sim.casim.shared_sensor=true", "sim.casim.unwrapped_heading_error=true"]
COMBOS = {
    "base": ["sim.casim.dest_scale=fixed"],
    "route": ["sim.casim.dest_scale=route"],
    "training": ["sim.casim.dest_scale=fixed", "cas.w_c=training"],
    "both": ["sim.casim.dest_scale=route", "cas.w_c=training"],
    # the authors' default training target (q_lo + delta); its networks are keyed apart and
    # must be trained first: python -m dac.train correction=<enc> correction.target=sum seed=<k>
    "sum": ["sim.casim.dest_scale=fixed", "correction.target=sum"],
    "all": ["sim.casim.dest_scale=route", "cas.w_c=training", "correction.target=sum"],
}


def sweep_root(sweep: str) -> Path:
    from dac.core.config import compose

    return Path(compose([]).paths.multirun) / sweep


def commands(cas: str, wc: float, sweep: str, rates, seeds, train_seeds, combos, extra):
    py = [sys.executable, "-m", "dac.run", "--multirun", "sim=airspace",
          "rate=" + ",".join(f"{r:g}" for r in rates), "seed=" + ",".join(map(str, seeds)),
          *CASIM, "hydra/launcher=joblib", "hydra.launcher.n_jobs=1", "sim.progress=false"]
    out = [py + ["cas=nocas", f"sweep_id={sweep}/nocas", *extra]]
    for name in combos:
        over = list(COMBOS[name])
        if not any(o.startswith("cas.w_c=") for o in over):
            over.append(f"cas.w_c={wc:g}")
        out.append(py + [f"cas={cas}", *over, "cas.train_seed=" + ",".join(map(str, train_seeds)),
                         f"sweep_id={sweep}/{cas}_{name}", *extra])
    return out


def compact(df: pd.DataFrame) -> None:
    """Per CAS and metric: rate x combination, mean ± s.e. (seeds) and the paper's tolerance
    verdict (`ok` / `OUT`: within 2 s.e. + 15 % of the paper's value, as casim_table)."""
    from benchmarks.fidelity.casim_table import fmt, tolerance_gap
    from dac.core import paper
    from dac.sim import metrics

    ref = paper.performance_wide().set_index(["cas", "rate"])
    tags = [t for t in COMBOS if t in set(df["tag"])]
    for cas, g in df[df["cas"] != "nocas"].groupby("cas"):
        for col, dec in (("nmac_paper", 2), ("route_len_norm", 3)):
            print(f"\n**{paper.CAS_LABELS.get(cas, cas)}, {col}** (seeds per cell in brackets)\n")
            print("| rate | paper | " + " | ".join(tags) + " |\n|" + "---|" * (len(tags) + 2))
            for rate, r in g.groupby("rate"):
                pv, pse = ref.loc[(cas, int(rate)), [col, f"{col}_se"]]
                cells = []
                for t in tags:
                    x = r.loc[r["tag"] == t, col]
                    if x.empty:
                        cells.append("-")
                        continue
                    m, se = metrics.mean_se(x)
                    cells.append(f"{fmt(m, se, dec)} ({x.size}) "
                                 f"{'ok' if tolerance_gap(m, se, pv) <= 0 else 'OUT'}")
                print(f"| {rate:g} | {pv:.{dec}f} ± {pse:.{dec}f} | " + " | ".join(cells) + " |")


def verdicts(df: pd.DataFrame) -> None:
    """Per CAS, metric and rate: which combinations are within tolerance of the paper
    (2 s.e. + 15 %), and the nearest combination where none is."""
    from benchmarks.fidelity.casim_table import tolerance_gap
    from dac.core import paper
    from dac.sim import metrics

    ref = paper.performance_wide().set_index(["cas", "rate"])
    tags = [t for t in COMBOS if t in set(df["tag"])]
    print("| CAS | metric | " + " | ".join(f"{r:g}" for r in sorted(set(df["rate"])))
          + " |\n|---|---|" + "---|" * df["rate"].nunique())
    for cas, g in df[df["cas"] != "nocas"].groupby("cas"):
        for col, dec in (("nmac_paper", 2), ("route_len_norm", 3)):
            cells = []
            for rate, r in g.groupby("rate"):
                pv = ref.loc[(cas, int(rate)), col]
                ok, gaps = [], {}
                for t in tags:
                    x = r.loc[r["tag"] == t, col]
                    if x.empty:
                        continue
                    m, se = metrics.mean_se(x)
                    gaps[t] = (tolerance_gap(m, se, pv), m)
                    if gaps[t][0] <= 0:
                        ok.append(t)
                if ok:
                    cells.append("ok: " + ", ".join(ok))
                else:
                    best = min(gaps, key=lambda t: gaps[t][0])
                    cells.append(f"none (nearest {best} {gaps[best][1]:.{dec}f} vs {pv:.{dec}f})")
            print(f"| {paper.CAS_LABELS.get(cas, cas)} | {col} | " + " | ".join(cells) + " |")


def table(sweep: str, short: bool = False, verdict: bool = False) -> None:
    from benchmarks.fidelity.casim_table import print_tables, with_d_tv
    from dac.analysis import summary as analysis

    root = sweep_root(sweep)
    nocas = analysis.load_kind(root / "nocas", "airspace", verbose=False)
    frames, tags = [], set()
    for folder in sorted(p for p in root.iterdir() if p.is_dir() and p.name != "nocas"):
        combo = folder.name.rsplit("_", 1)[1]
        df = analysis.load_kind(folder, "airspace", verbose=False)
        if not df.empty:
            frames.append(df.assign(tag=combo))
            tags.add(combo)
    frames += [nocas.assign(tag=t) for t in tags]
    df = pd.concat(frames, ignore_index=True)
    df["mode"] = analysis.sim_mode(df)
    df["nmac_casim_order"] = float("nan")
    order = {c: i for i, c in enumerate(COMBOS)}
    df = df.sort_values("tag", key=lambda s: s.map(order), kind="stable")
    df = df[df["tag"].isin(COMBOS)]
    if verdict:
        verdicts(df)
    elif short:
        compact(df)
    else:
        print_tables(with_d_tv(df))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("run", "table"))
    ap.add_argument("--sweep", default="casim18")
    ap.add_argument("--cas", default="corrected_closest")
    ap.add_argument("--wc", type=float, default=0.02, help="the held-out weight of `base`")
    ap.add_argument("--rates", type=float, nargs="+", default=[5, 10, 20, 40, 60])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--train-seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--combos", nargs="+", default=list(COMBOS), choices=list(COMBOS))
    ap.add_argument("--compact", action="store_true",
                    help="table: rate x combination per metric instead of casim_table's")
    ap.add_argument("--verdicts", action="store_true",
                    help="table: per cell, the combinations within the paper's tolerance")
    args, extra = ap.parse_known_args(argv)
    extra = [o for o in extra if o != "--"]
    if args.what == "table":
        table(args.sweep, args.compact, args.verdicts)
        return
    for cmd in commands(args.cas, args.wc, args.sweep, args.rates, args.seeds,
                        args.train_seeds, args.combos, extra):
        print("$ " + " ".join(cmd[2:]), flush=True)
        subprocess.run(cmd, check=True)


if __name__ == "__main__":
    main()
