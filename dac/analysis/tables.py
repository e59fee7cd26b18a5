"""The tables the pages cite, written from the committed results (`results/<experiment>/`,
exported by `python -m dac.publish export`). Each generator returns Markdown; `generators()`
names them for the pages' `<!-- dac:table NAME -->` blocks (`dac.analysis.pages`).

Every number comes from the committed rows through the same summaries the notebooks use
(`dac.analysis.summary`); nothing here is typed by hand but the paper's own values, which come
from `dac.core.paper`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import lru_cache, partial
from pathlib import Path

import numpy as np
import pandas as pd

from dac.analysis import budget, pareto, plotting, robustness
from dac.analysis import summary as analysis
from dac.analysis.budget import ci_text
from dac.analysis.pages import PageError
from dac.core import paper
from dac.core.config import PROJECT_ROOT

RESULTS_DIR = PROJECT_ROOT / "results"
MANIFEST = "manifest.json"
# the headline's metrics: (title, decimals)
HEADLINE = {"nmac_paper": ("NMAC / flight hour (×10⁻³), the paper's definition", 2),
            "route_len_norm": ("Normalized route length", 3)}


def experiment_dir(name: str, root: Path | None = None) -> Path:
    path = Path(root or RESULTS_DIR) / name
    if not (path / MANIFEST).exists():
        raise PageError(f"no committed results for experiment {name!r} ({path / MANIFEST} is "
                        f"missing): export them with `python -m dac.publish export {name} ...`")
    return path


@lru_cache(maxsize=32)
def _load(path: str, kind: str, selection: bool) -> pd.DataFrame:
    return analysis.load_kind(path, kind, verbose=False, selection=selection)


def runs(name: str, kind: str = "airspace", selection: bool = False,
         root: Path | None = None) -> pd.DataFrame:
    """The committed rows of one experiment and kind (labelled, as the notebooks load them)."""
    df = _load(str(experiment_dir(name, root)), kind, selection)
    if df.empty:
        raise PageError(f"experiment {name!r} has no committed {kind} rows")
    return df.copy()


def manifest(name: str, root: Path | None = None) -> dict:
    return json.loads((experiment_dir(name, root) / MANIFEST).read_text())


def _mode_cells(raw: pd.DataFrame, value: str) -> dict:
    """{(cas, mode): {"rates": {rate: (mean, se)}, "w_c": flown weights}} over every row."""
    raw = raw.assign(_mode=analysis.sim_mode(raw))
    out = {}
    for (cas, mode), g in raw.groupby(["cas", "_mode"], sort=False):
        labels = sorted(g["label"].unique())
        if len(labels) > 1:
            raise PageError(f"{cas} in the {mode} mode has several variants {labels}: the "
                            "headline shows one row per CAS and mode")
        cells = {}
        for rate, r in g.groupby("rate"):
            x = r[value].to_numpy(float)
            se = float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else float("nan")
            cells[float(rate)] = (float(x.mean()), se)
        w_c = sorted(g["w_c"].dropna().unique()) if "w_c" in g else []
        out[(cas, mode)] = {"rates": cells, "w_c": w_c}
    return out


def _wc_text(w: list) -> str:
    return "/".join(f"{x:g}" for x in w) if w else ""


def headline(name: str, value: str, root: Path | None = None) -> str:
    """One row per CAS, each cell "paper | ours | ours in the CASIM mode" (mean ± s.e. over
    every run of the cell: seeds, and networks for a corrected CAS)."""
    raw = runs(name, "airspace", root=root)
    cells = _mode_cells(raw, value)
    decimals = HEADLINE[value][1]
    ref = paper.performance()
    ref = ref[ref["metric"] == value].set_index(["cas", "rate"])["value"]
    rates = sorted({r for c in cells.values() for r in c["rates"]})
    cas_names = sorted({cas for cas, _ in cells}, key=plotting.cas_sort_key)
    rows = []
    for cas in cas_names:
        ours, casim = cells.get((cas, "default")), cells.get((cas, analysis.CASIM_MODE))
        title = plotting.cas_label(cas)
        if not any((cas, float(r)) in ref.index for r in rates):
            title += " (not in the paper)"
        wc = [f"w_c {_wc_text(c['w_c'])}" if i == 0 else f"CASIM: {_wc_text(c['w_c'])}"
              for i, c in enumerate((ours, casim)) if c and c["w_c"]]
        if wc:
            title += f" ({'; '.join(wc)})"
        row = {"CAS": title}
        for rate in rates:
            p = ref.get((cas, rate), np.nan)
            parts = [plotting.fmt_pm(p, decimals=decimals) if np.isfinite(p) else "-"]
            for c in (ours, casim):
                m = c["rates"].get(rate) if c else None
                parts.append(plotting.fmt_pm(m[0], m[1], decimals) if m else "-")
            row[f"{rate:g}"] = " \\| ".join(parts)
        rows.append(row)
    return plotting.to_markdown(pd.DataFrame(rows))


def code_state(name: str, root: Path | None = None) -> str:
    """One sentence: the commits (and dirty flags) that flew the experiment's rows, and the
    commit and date of the export."""
    m = manifest(name, root)
    states = m.get("code_states", [])
    parts = [f"`{s['code_commit'][:10]}`{' (dirty)' if s['code_dirty'] else ''}: {s['rows']} "
             "rows" for s in states]
    one = len(states) == 1 and not states[0]["code_dirty"]
    return (f"Flown by {'one code state' if one else 'several code states'} "
            f"({'; '.join(parts)}); exported {m['exported_utc'][:10]} at "
            f"`{m['exported_by']['code_commit'][:10]}` on {m['machine']['summary']}.")


def stage_times(name: str, root: Path | None = None) -> str:
    """The run's stage wall times (s) as it recorded them (`timings.json`): one row per stage,
    or, for a run split over sittings (its `sittings` list), one per sitting and stage with
    the code state that ran it; a stage not timed in a sitting is left blank."""
    t = manifest(name, root).get("timings") or {}
    if not t:
        raise PageError(f"experiment {name!r} recorded no stage times")
    sittings = t.get("sittings")
    if not sittings:
        return plotting.to_markdown(pd.DataFrame(
            [{"stage": k.removesuffix("_s"), "wall (s)": v} for k, v in t.items()
             if isinstance(v, (int, float))]))
    rows = []
    for i, sit in enumerate(sittings, 1):
        for k, v in sit.items():
            if k.endswith("_s"):
                rows.append({"sitting": i, "stages run": ", ".join(sit.get("stages", [])),
                             "code": str(sit.get("code_commit", ""))[:10],
                             "stage": k.removesuffix("_s"),
                             "wall (s)": "" if v is None else f"{v:,.0f}"})
    return plotting.to_markdown(pd.DataFrame(rows))


def wc_selection(name: str, root: Path | None = None) -> str:
    """Every evaluation weight flown on the held-out seeds: mean ± s.e. of NMAC rate and route
    length over seeds x networks x rates, and the one the study chose."""
    sel = runs(name, "airspace", selection=True, root=root)
    chosen = manifest(name, root).get("wc_selection", {}).get("chosen_w_c", {})
    rows = []
    for (cas, w), g in sel.groupby(["cas", "w_c"]):
        n, r = g["nmac_paper"].to_numpy(float), g["route_len_norm"].to_numpy(float)

        def se(x):
            return x.std(ddof=1) / np.sqrt(x.size) if x.size > 1 else float("nan")

        rows.append({"_o": plotting.cas_sort_key(cas), "CAS": plotting.cas_label(cas),
                     "w_c": f"{w:g}", "runs": len(n),
                     "NMAC rate (×10⁻³)": plotting.fmt_pm(n.mean(), se(n), 3),
                     "route length": plotting.fmt_pm(r.mean(), se(r), 3),
                     "chosen": "yes" if chosen.get(cas) == w else ""})
    df = pd.DataFrame(rows).sort_values(["_o", "w_c"]).drop(columns="_o")
    return plotting.to_markdown(df)


def spread(name: str, root: Path | None = None) -> str:
    """`analysis.network_spread` of the NMAC rate per corrected CAS and rate (our mode)."""
    raw = runs(name, "airspace", root=root)
    raw = raw[analysis.sim_mode(raw) == "default"]
    s = analysis.network_spread(raw[raw["cas"].str.startswith("corrected_")])
    if s.empty:
        raise PageError(f"experiment {name!r} has no corrected-CAS rows for the spread")
    s = s.assign(_o=s["cas"].map(plotting.cas_sort_key)).sort_values(["_o", "rate"])
    return plotting.to_markdown(pd.DataFrame({
        "CAS": s["cas"].map(plotting.cas_label), "rate": s["rate"].map("{:g}".format),
        "networks x seeds": [f"{a} x {b}" for a, b in zip(s["networks"], s["seeds"],
                                                           strict=True)],
        "mean": s["mean"].map("{:.3f}".format), "s.e. (all runs)": s["se"].map("{:.3f}".format),
        "s.e. of network means": s["se_networks"].map("{:.3f}".format),
        "s.e. of traffic means": s["se_traffic"].map("{:.3f}".format),
        "dominant": s["dominant"]}))


def stress(name: str, root: Path | None = None) -> str:
    """P(NMAC) per CAS and number of aircraft N, the paper's in brackets."""
    df = runs(name, "stress", root=root)
    ref = paper.stress().set_index(["cas", "n_aircraft"])["p_nmac"]
    ns = sorted(df["n_aircraft"].unique())
    rows = []
    for cas in sorted(df["cas"].unique(), key=plotting.cas_sort_key):
        g = df[df["cas"] == cas]
        row = {"N": plotting.cas_label(cas)}
        for n in ns:
            c = g[g["n_aircraft"] == n]
            p, _ = analysis.pooled_proportion(c, "p_nmac", "episodes")
            cell = f"{p:.4f}"
            if (cas, n) in ref.index:
                cell += f" ({ref[(cas, n)]:.4f})"
            row[f"{n:g}"] = cell
        rows.append(row)
    return plotting.to_markdown(pd.DataFrame(rows))


def _fmt_or_blank(value, spec: str) -> str:
    return "" if pd.isna(value) else format(value, spec)


def verdict_settings(name: str, root: Path | None = None) -> dict:
    """The verdict settings of experiment `name` (its verdict.json, kept in the manifest)."""
    vd = manifest(name, root).get("verdict")
    if not vd:
        raise PageError(f"experiment {name!r} is not a verdict run (no verdict settings in "
                        "its manifest)")
    return vd


def verdict_rows(name: str, root: Path | None = None) -> pd.DataFrame:
    """The committed rows of verdict experiment `name` as `budget.load_rows` gives them from
    an outputs folder: knob columns, `knob` label, `split` (tune/report, from the sweep each
    row was flown in) and `train_seed` (NaN for a CAS without networks)."""
    vd = verdict_settings(name, root)
    df = runs(name, root=root)
    df = df.assign(split=df["source"].astype(str).str.split("/").str[1])
    df = df[df["split"].isin(budget.SPLITS)]
    rows = pareto.knob_rows(df, vd["grids"])
    if "train_seed" not in rows:
        rows["train_seed"] = np.nan
    return rows


@lru_cache(maxsize=8)
def _verdict_table(name: str, root: Path | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    vd = verdict_settings(name, root)
    rows = verdict_rows(name, root)
    if not (rows["split"] == "report").any():
        raise PageError(f"experiment {name!r} has no reported rows yet (its report stage has "
                        "not run)")
    # a rate whose report has not run yet is left out (its choices: `verdict_choices`)
    reported = rows.loc[rows["split"] == "report", "rate"].unique()
    rows = rows[rows["rate"].isin(reported)]
    # rates ascending (a sitting's verdict.json names only the rates it ran)
    return budget.budget_table(rows, {**vd, "rates": sorted(set(rows["rate"].astype(float)))})


def verdict_table(name: str, root: Path | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The budget table and the paper's settings of verdict experiment `name` read from its
    committed rows (`budget.budget_table`; copies)."""
    table, paper_rows = _verdict_table(name, root)
    return table.copy(), paper_rows.copy()


def verdict_budget(name: str, root: Path | None = None) -> str:
    """The verdict's budget table: per rate, budget and CAS the setting chosen on the
    held-out seeds, read on the reported ones (95 % intervals, networks a random effect),
    its paired difference to the budget's best CAS (chosen on the held-out seeds) and the
    call after Holm's adjustment over every comparison of the table."""
    table, _ = verdict_table(name, root)
    # the CAS in the pages' order within each (direction, rate, budget) group
    group = table.groupby(["direction", "rate", "budget"], sort=False).ngroup()
    table = table.assign(_g=group, _c=table["cas"].map(plotting.cas_sort_key)).sort_values(
        ["_g", "_c"], kind="stable").drop(columns=["_g", "_c"])
    what = {"route": "route ≤", "nmac": "NMAC ≤"}
    objective = {"route": "NMAC", "nmac": "route"}
    spec = {"route": ".3g", "nmac": ".3f"}
    out = pd.DataFrame({
        "rate": table["rate"].map(lambda r: f"{r:g}"),
        "budget": [f"{what[d]} {b:g}" for d, b in zip(table["direction"], table["budget"],
                                                       strict=True)],
        "CAS": table["cas"].map(plotting.cas_label),
        "setting": [k if st == "chosen" else ("none within the budget" if k is None or
                                              pd.isna(k) else f"{k} ({st})")
                    for k, st in zip(table["knob"], table["status"], strict=True)],
        "NMAC (×10⁻³) [95% CI]": [ci_text(r[budget.Y], r[f"{budget.Y}_lo"], r[f"{budget.Y}_hi"],
                                      ".3g") for _, r in table.iterrows()],
        "route [95% CI]": [ci_text(r[budget.X], r[f"{budget.X}_lo"], r[f"{budget.X}_hi"], ".3f")
                           for _, r in table.iterrows()],
        "networks × seeds": [f"{int(n)}×{int(s)}" if n else "" for n, s in
                             zip(table["networks"], table["seeds"], strict=True)],
        "difference to the best": [
            "" if pd.isna(r["diff"]) else objective[r["direction"]] + " " + ci_text(
                r["diff"], r["diff_lo"], r["diff_hi"], spec[r["direction"]])
            for _, r in table.iterrows()],
        "p (Holm)": table["p_holm"].map(lambda v: _fmt_or_blank(v, ".2g")),
        "call": [_call_text(c, b) for c, b in zip(table["call"], table["best"], strict=True)],
    })
    return plotting.to_markdown(out)


def _call_text(call: str, best: str) -> str:
    """A call of `budget.compare` with the CAS's names as the pages print them."""
    if not call:
        return ""
    if call.endswith(" lower"):
        return f"{plotting.cas_label(call[:-len(' lower')])} lower"
    return call


def _names(cas) -> str:
    return ", ".join(plotting.cas_label(c) for c in sorted(cas, key=plotting.cas_sort_key))


def verdict_summary(name: str, root: Path | None = None) -> str:
    """The verdict in one row per (rate, budget): the best CAS (chosen on the held-out
    seeds) with its reported objective, the CAS whose difference to it is not significant
    after Holm's adjustment, and those significantly worse (better: named so)."""
    table, _ = verdict_table(name, root)
    what = {"route": "route ≤", "nmac": "NMAC ≤"}
    rows = []
    for (direction, rate, b), g in table.groupby(["direction", "rate", "budget"], sort=False):
        best = g["best"].iloc[0]
        objective = budget.DIRECTIONS[direction][1]
        unit = "NMAC" if objective == budget.Y else "route"
        spec = ".3g" if objective == budget.Y else ".3f"
        if not best:
            rows.append({"rate": f"{rate:g}", "budget": f"{what[direction]} {b:g}",
                         "best on the held-out seeds": "no CAS within the budget",
                         "its reported value [95% CI]": "", "not significantly different": "",
                         "significantly worse": "", "significantly better": "",
                         "not read": ""})
            continue
        top = g[g["cas"] == best].iloc[0]
        same = g[g["call"] == "no significant difference"]["cas"]
        worse = g[g["call"] == f"{best} lower"]["cas"]
        better = g[g["call"].str.endswith(" lower") & (g["call"] != f"{best} lower")]["cas"]
        unread = g[(g["status"] != "chosen") & g["knob"].notna()]["cas"]
        rows.append({
            "rate": f"{rate:g}", "budget": f"{what[direction]} {b:g}",
            "best on the held-out seeds": f"{plotting.cas_label(best)} ({top['knob']})",
            "its reported value [95% CI]": (
                f"{unit} " + ci_text(top[objective], top[f"{objective}_lo"],
                                 top[f"{objective}_hi"], spec)
                if top["status"] == "chosen" else top["status"]),
            "not significantly different": _names(same), "significantly worse": _names(worse),
            "significantly better": _names(better), "not read": _names(unread)})
    return plotting.to_markdown(pd.DataFrame(rows))


def verdict_overview(name: str, root: Path | None = None) -> str:
    """The verdict at a glance: one row per rate, one column per budget (NMAC budgets, which
    differ by rate, by rank with the value in the cell), each cell the best CAS on the
    held-out seeds, `*` where every other CAS read there is significantly worse after Holm,
    else `≈` and the CAS not significantly different from it (`!` and a name: a CAS
    significantly better on the reported seeds)."""
    table, _ = verdict_table(name, root)
    rows: dict = {}
    for (direction, rate, b), g in table.groupby(["direction", "rate", "budget"], sort=False):
        best = g["best"].iloc[0]
        rec = rows.setdefault(rate, {"rate": f"{rate:g}"})
        if direction == "route":
            col, where = f"route ≤ {b:g}", ""
        else:       # NMAC budgets differ by rate: columns by rank, the value in the cell
            mine = sorted(table.loc[(table["direction"] == "nmac") & (table["rate"] == rate),
                                    "budget"].unique())
            col, where = f"NMAC budget {mine.index(b) + 1}", f"≤ {b:g}: "
        if not best:
            rec[col] = where + "none"
            continue
        same = g[g["call"] == "no significant difference"]["cas"]
        better = g[g["call"].str.endswith(" lower") & (g["call"] != f"{best} lower")]["cas"]
        text = where + plotting.cas_label(best)
        if len(better):
            text += " ! " + _names(better) + " better"
        elif len(same):
            text += " ≈ " + _names(same)
        elif (g["call"] == f"{best} lower").any():
            text += " *"
        rec[col] = text
    return plotting.to_markdown(pd.DataFrame(list(rows.values())).fillna(""))


def verdict_paper_settings(name: str, root: Path | None = None) -> str:
    """The paper's settings (the verdict's `paper_settings`) flown on the reported seeds:
    NMAC and route with 95 % intervals, beside the paper's published values."""
    _, paper_rows = verdict_table(name, root)
    if paper_rows.empty:
        raise PageError(f"experiment {name!r}: no paper setting was flown on the reported "
                        "seeds")
    ref = paper.performance_wide()
    out = []
    for _, r in paper_rows.iterrows():
        p = ref[(ref["cas"] == r["cas"]) & (ref["rate"] == r["rate"])]
        out.append({
            "rate": f"{r['rate']:g}", "CAS": plotting.cas_label(r["cas"]),
            "setting": r["knob"],
            "NMAC (×10⁻³) [95% CI]": ci_text(r[budget.Y], r[f"{budget.Y}_lo"],
                                         r[f"{budget.Y}_hi"], ".3g"),
            "route [95% CI]": ci_text(r[budget.X], r[f"{budget.X}_lo"], r[f"{budget.X}_hi"],
                                  ".3f"),
            "networks × seeds": f"{int(r['networks'])}×{int(r['seeds'])}",
            "paper NMAC": _fmt_or_blank(p[budget.Y].iloc[0], ".3g") if len(p) else "",
            "paper route": _fmt_or_blank(p[budget.X].iloc[0], ".3f") if len(p) else ""})
    return plotting.to_markdown(pd.DataFrame(out))


def verdict_choices(name: str, root: Path | None = None) -> str:
    """The verdict's rule read on its held-out seeds alone (its `tune` sweep, `budget.choose`):
    per rate, budget and CAS, the setting it will fly on the reported seeds and that setting's
    held-out means over tune seeds x tune networks. Chosen before any reported seed flies."""
    vd = verdict_settings(name, root)
    rows = verdict_rows(name, root)
    rows = rows[rows["split"] == "tune"]
    if rows.empty:
        raise PageError(f"experiment {name!r} has no held-out (tune) rows yet")
    rates = sorted(float(r) for r in rows["rate"].unique())
    carry = pareto.knob_columns(vd["grids"])
    chosen = budget.choose(rows, budget.budgets(vd, rates), carry)
    counts = budget.setting_means(rows, "tune")[["rate", "cas", "knob", "runs"]]
    chosen = chosen.merge(counts, on=["rate", "cas", "knob"], how="left")
    what = {"route": "route within", "nmac": "NMAC within"}
    out = pd.DataFrame({
        "_o": [(r, d != "route", b, plotting.cas_sort_key(c)) for r, d, b, c in
               zip(chosen["rate"], chosen["direction"], chosen["budget"], chosen["cas"],
                   strict=True)],
        "rate": chosen["rate"].map(lambda r: f"{r:g}"),
        "budget": [f"{what[d]} {b:g}" for d, b in zip(chosen["direction"], chosen["budget"],
                                                       strict=True)],
        "CAS": chosen["cas"].map(plotting.cas_label),
        "chosen setting": chosen["knob"].fillna("none within the budget"),
        "held-out NMAC (×10⁻³)": chosen["tune_nmac"].map(lambda v: _fmt_or_blank(v, ".3g")),
        "held-out route": chosen["tune_route"].map(lambda v: _fmt_or_blank(v, ".3f")),
        "runs": chosen["runs"].map(lambda v: _fmt_or_blank(v, ".0f")),
        "settings tried": chosen["settings_tried"],
    })
    return plotting.to_markdown(out.sort_values("_o", kind="stable").drop(columns="_o"))


def surveillance_rows(name: str, root: Path | None = None) -> pd.DataFrame:
    """The robustness table of surveillance experiment `name` (`python -m dac.robustness`)
    from its committed rows and the verdict's choices it flew (its surveillance.json, kept in
    the manifest): `robustness.verdict_table`."""
    record = manifest(name, root).get("surveillance")
    if not record:
        raise PageError(f"experiment {name!r} has no surveillance record (surveillance.json)")
    return robustness.verdict_table(runs(name, "airspace", root=root), record["verdict_grids"],
                                    pd.DataFrame(record["choices"]))


def surveillance_table(name: str, root: Path | None = None) -> str:
    """Every condition's rows of the robustness table (`robustness.markdown`)."""
    return robustness.markdown(surveillance_rows(name, root))


def surveillance_stress(name: str, root: Path | None = None) -> str:
    """The stress test of surveillance experiment `name` (`robustness.stress_table`: P(NMAC)
    averaged over 2-7 aircraft, per budget, level and CAS, against the budget's best)."""
    record = manifest(name, root).get("surveillance") or {}
    if "stress" not in record:
        raise PageError(f"experiment {name!r} has no surveillance record with a stress test")
    t = robustness.stress_table(runs(name, "stress", root=root), record["verdict_grids"],
                                pd.DataFrame(record["choices"]), record["stress"]["rate"])
    return robustness.markdown(t, "P(NMAC) over 2-7 aircraft", 3)


def surveillance_summary(name: str, root: Path | None = None) -> str:
    """One row per (rate, budget): the budget's best CAS on the verdict's held-out seeds, and
    per condition (surveillance level, unequipped share) its NMAC and whether it holds (no
    CAS significantly below it after Holm), else the CAS below it and by how much."""
    t = surveillance_rows(name, root)
    out = []
    for (rate, bud), g in t.groupby(["rate", "budget"], sort=True):
        ref = g["reference"].iloc[0]
        rec = {"rate": f"{rate:g}", "budget": bud, "best (held-out)": plotting.cas_label(ref)}
        for (level, share), c in g.groupby(["level", "unequipped"], sort=False):
            mine = c[c["cas"] == ref]
            below = c[c["significant"] & (c["diff"] < 0)].sort_values("mean")
            text = "" if mine.empty else f"{mine['mean'].iloc[0]:.2f}"
            if len(below):
                b = below.iloc[0]
                text += (f", {plotting.cas_label(b['cas'])} lower by {-b['diff']:.2f} "
                         f"[{-b['diff_hi']:.2f}, {-b['diff_lo']:.2f}]")
            else:
                text += " holds"
            rec[f"{level}, {share:.0%} unequipped"] = text
        out.append(rec)
    levels = list(dict.fromkeys(["ideal", "adsb", "degraded", *t["level"]]))
    order = sorted((c for c in out[0] if "unequipped" in c),
                   key=lambda c: (levels.index(c.split(",")[0]), c)) if out else []
    df = pd.DataFrame(out)
    return plotting.to_markdown(df[["rate", "budget", "best (held-out)", *order]])


def surveillance_levels() -> str:
    """The surveillance presets of conf/sim/surveillance, one row each (ideal first)."""
    from omegaconf import OmegaConf

    from dac.core.config import CONF_DIR

    cols = {"pos_sigma_m": "position σ per axis (m)", "heading_sigma_deg": "heading σ (deg)",
            "speed_sigma_ms": "speed σ (m/s)", "latency_steps": "latency (steps)",
            "dropout_p": "dropout", "hold_steps": "hold (steps)"}
    rows = []
    for f in sorted((CONF_DIR / "sim" / "surveillance").glob("*.yaml"),
                    key=lambda f: (f.stem != "ideal", f.stem)):
        level = OmegaConf.to_container(OmegaConf.load(f))
        rows.append({"level": f"`{f.stem}`", **{v: f"{level[k]:g}" for k, v in cols.items()}})
    return plotting.to_markdown(pd.DataFrame(rows))


def generators(root: Path | None = None) -> dict[str, Callable[[], str]]:
    """Every table a page may cite, by block name (`<experiment>/<table>`), for each committed
    experiment under `root` (default `results/`), and the tables read from conf/
    (`conf/<table>`)."""
    root = Path(root or RESULTS_DIR)
    out: dict[str, Callable[[], str]] = {"conf/surveillance_levels": surveillance_levels}
    for m in sorted(root.glob(f"*/{MANIFEST}")):
        name = m.parent.name
        out[f"{name}/code_state"] = partial(code_state, name, root)
        kinds = json.loads(m.read_text()).get("kinds", {})
        if "airspace" in kinds:
            out[f"{name}/nmac"] = partial(headline, name, "nmac_paper", root)
            out[f"{name}/route"] = partial(headline, name, "route_len_norm", root)
            out[f"{name}/spread"] = partial(spread, name, root)
        if "airspace_selection" in kinds:
            out[f"{name}/wc_selection"] = partial(wc_selection, name, root)
        if "stress" in kinds:
            out[f"{name}/stress"] = partial(stress, name, root)
        if json.loads(m.read_text()).get("verdict"):
            out[f"{name}/verdict_choices"] = partial(verdict_choices, name, root)
            out[f"{name}/verdict_budget"] = partial(verdict_budget, name, root)
            out[f"{name}/verdict_summary"] = partial(verdict_summary, name, root)
            out[f"{name}/verdict_overview"] = partial(verdict_overview, name, root)
            out[f"{name}/verdict_paper_settings"] = partial(verdict_paper_settings, name, root)
        if json.loads(m.read_text()).get("surveillance"):
            out[f"{name}/surveillance_table"] = partial(surveillance_table, name, root)
            out[f"{name}/surveillance_summary"] = partial(surveillance_summary, name, root)
            if "stress" in kinds:
                out[f"{name}/surveillance_stress"] = partial(surveillance_stress, name, root)
        if json.loads(m.read_text()).get("timings"):
            out[f"{name}/stage_times"] = partial(stage_times, name, root)
    return out
