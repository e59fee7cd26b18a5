"""Analysis of result files: what kind each holds, study variants, repeated cells, D_TV,
summary tables over seeds. What `dac.report`'s notebooks use, and what a user's own
notebook should use (one definition of each).

    from dac.analysis import summary as analysis
    raw = analysis.load_kind(RESULTS, "airspace")      # labelled rows, repeats dropped
    summary = analysis.airspace_summary(analysis.add_d_tv(raw))

Loading goes through `dac.analysis.results.load_results`: a missing folder, one without results, or
an unreadable file is an error naming it (`strict=False` skips unreadable files with a
warning). Relative paths resolve against the project root (`dac.core.config.project_path`),
never the current folder.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from dac.analysis import results
from dac.analysis.plotting import cas_label, cas_sort_key
from dac.core.config import is_non_result, project_path
from dac.sim.metrics import ENCOUNTER_BINS, mean_se, total_variation

__all__ = ["ENCOUNTER_BINS", "mean_se", "total_variation"]  # re-exported for the notebooks

KINDS = ("airspace", "stress", "alerts", "slices", "trajectories", "training")
# columns that identify a result kind when a file has no `sim` column
_KIND_COLUMNS = {
    "airspace": {"cas", "rate", "nmac_paper", "route_len_norm"},
    "stress": {"cas", "n_aircraft", "p_nmac"},
    "alerts": {"cas", "n_intruders", "alert_freq"},
    "trajectories": {"cas", "aircraft", "t", "x", "y"},
    "slices": {"cas", "x", "y", "advisory"},
    "training": {"step", "episode_return"},
}
# override keys that name a sweep cell rather than a variant of the study
# (a corrected CAS's trained network, cas.train_seed, is a sample like the traffic seed)
_CELL_KEYS = {"cas", "rate", "seed", "sim", "sweep_id", "cas.train_seed"}


def _is_cell_key(key: str) -> bool:
    """Whether an override key names a sweep cell or a setting that changes no result (so
    it does not make a variant of the study)."""
    return key in _CELL_KEYS or key.startswith("hydra") or is_non_result(key)




def resolve(path) -> Path:
    """`path` as an absolute path: as given if absolute, else under the project root."""
    return Path(project_path(path))


def kind_of(df: pd.DataFrame) -> str | None:
    """Which experiment a result frame holds: its `sim` column, else its columns."""
    for col in ("sim",):
        if col in df and df[col].notna().any():
            value = str(df[col].dropna().iloc[0])
            if value in KINDS:
                return value
    cols = set(df.columns)
    for kind, needed in _KIND_COLUMNS.items():  # trajectories before slices: both have x, y
        if needed <= cols:
            return kind
    if "choice_sim" in df and df["choice_sim"].notna().any():
        value = str(df["choice_sim"].dropna().iloc[0])
        if value in KINDS:
            return value
    return None


def is_selection_run(path) -> bool:
    """Whether a result file lies in a study's w_c selection folder (`WC_SELECTION_DIR`)."""
    return results.WC_SELECTION_DIR in Path(path).parts[:-1]


def load_kind(path, kind: str, query: str | None = None, verbose: bool = True,
              strict: bool = True, selection: bool = False) -> pd.DataFrame:
    """Rows of experiment `kind` from every parquet under `path` (files classified one by
    one, so experiments with different columns do not mix), with a `path` column and the
    `label`/`variant` columns of `add_labels`, repeats dropped (`drop_repeats`). The w_c
    selection runs of a study (held-out seeds, under `wc_selection/`) are left out, or are
    all that is returned with `selection=True`. An empty frame if the folder holds results
    but none of this kind; a missing folder, one without any result file, or an unreadable
    file (unless `strict=False`) raises ResultsError."""
    frames = [df for p, df in results.read_results(resolve(path), strict=strict)
              if not df.empty and kind_of(df) == kind and is_selection_run(p) == selection]
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    if query:
        df = df.query(query)
    if "cas" not in df:
        return df
    df = add_labels(df, verbose=verbose)
    df = drop_repeats(df, kind, verbose=verbose)
    note = code_states_note(df)
    if verbose and note:
        print(f"[note] {kind}: {note}")
    return df


def code_states(df: pd.DataFrame) -> pd.DataFrame:
    """Rows per code state (`code_commit`, `code_dirty`) of result rows; rows written before
    provenance was recorded count under commit "unrecorded"."""
    if df.empty:
        return pd.DataFrame(columns=["code_commit", "code_dirty", "rows"])
    commit = df["code_commit"] if "code_commit" in df else pd.Series("unrecorded", df.index)
    dirty = df["code_dirty"] if "code_dirty" in df else pd.Series(False, df.index)
    states = pd.DataFrame({"code_commit": commit.fillna("unrecorded"),
                           "code_dirty": dirty.fillna(False).astype(bool)})
    return (states.value_counts().rename("rows").reset_index()
            .sort_values(["rows", "code_commit"], ascending=[False, True], ignore_index=True))


def code_states_note(df: pd.DataFrame) -> str:
    """One sentence when the rows were flown by more than one code state, or by code that
    differed from its commit; "" for one clean commit."""
    states = code_states(df)
    if states.empty or (len(states) == 1 and not states["code_dirty"].iloc[0]):
        return ""
    parts = [f"{r.code_commit[:10]}{' (dirty)' if r.code_dirty else ''}: {r.rows} rows"
             for r in states.itertuples()]
    what = "more than one code state" if len(states) > 1 else "code that differed from its commit"
    return f"these results were flown by {what} ({'; '.join(parts)})"


# what identifies one result row of each kind (with `cas` and `variant`)
CELL_KEYS = {"airspace": ("rate", "seed", "train_seed"),
             "stress": ("n_aircraft", "seed", "train_seed"),
             "alerts": ("n_intruders", "seed", "train_seed"), "slices": ("x", "y", "train_seed"),
             "trajectories": ("aircraft", "t", "train_seed")}


def drop_repeats(df: pd.DataFrame, kind: str, verbose: bool = True) -> pd.DataFrame:
    """Keep one row per cell (the newest file's) where the same cell was run more than once
    (e.g. two sweeps with the same settings), so a repeat is not counted as another seed."""
    keys = ["cas", "variant", *(k for k in CELL_KEYS.get(kind, ()) if k in df)]
    if len(keys) <= 2 or "path" not in df:
        return df
    mtime = {p: os.path.getmtime(p) for p in df["path"].unique()}
    df = df.assign(_mtime=df["path"].map(mtime)).sort_values("_mtime", kind="stable")
    out = df.drop_duplicates(keys, keep="last").drop(columns="_mtime")
    if verbose and len(out) < len(df):
        print(f"[note] {kind}: {len(df) - len(out)} repeated rows (same cell run again) "
              "dropped, keeping the newest file's")
    return out.sort_index()


def _one_spelling(token: str) -> str:
    """`key=value` with a number spelt one way (`w_conflict=50` and `=50.0`, from results
    written before every override was given one spelling, are one variant: `=50`)."""
    key, eq, value = token.partition("=")
    try:
        number = float(value)
    except ValueError:
        return token
    if not eq or not math.isfinite(number):
        return token
    text = repr(number)
    return f"{key}={text.removesuffix('.0')}"


def _variant_tokens(overrides: str) -> tuple[str, ...]:
    out = []
    for tok in str(overrides or "").split():
        key = tok.split("=", 1)[0].lstrip("+~")
        # the simulator mode (sim.casim.*) is read from the rows' casim_* columns instead
        if not _is_cell_key(key) and not key.startswith("sim.casim."):
            out.append(_one_spelling(tok))
    return tuple(sorted(out))


# result columns that make two rows incomparable (never averaged together, never repeats of
# each other) even when the overrides do not say so (e.g. two presets' run durations)
DISTINGUISH = ("duration_s",)


def _distinguish(df: pd.DataFrame, columns, verbose: bool) -> pd.DataFrame:
    """Append `col=value` to the variant of every row whose variant holds several values of
    `col`, so rows of different `col` fall in different groups."""
    for col in columns:
        if col not in df or df[col].isna().all():
            continue
        n = df.groupby(["cas", "variant"], dropna=False)[col].transform("nunique")
        mixed = n > 1
        if mixed.any():
            tok = df[col].map(lambda v, c=col: f"{c}={v:g}" if isinstance(v, float) else f"{c}={v}")
            df.loc[mixed, "variant"] = [(v + " " + t).strip() for v, t in
                                        zip(df.loc[mixed, "variant"], tok[mixed], strict=True)]
            if verbose:
                print(f"[note] rows with different {col} kept apart: "
                      f"{sorted(set(df.loc[mixed, col]))}")
    return df


CASIM_MODE = "casim"   # rows flown with any of the authors' simulator behaviours on


def sim_mode(df: pd.DataFrame) -> pd.Series:
    """Per row: "casim" where any `casim_*` flag column is true (or, for
    `casim_dest_scale`, not "fixed"), else "default"."""
    cols = [c for c in df.columns if c.startswith("casim_")]
    if not cols:
        return pd.Series("default", index=df.index)
    flags = df[cols].fillna(False)
    on = ((flags != False) & (flags != "fixed")).any(axis=1)  # noqa: E712
    return on.map({True: CASIM_MODE, False: "default"})


def add_labels(df: pd.DataFrame, verbose: bool = True) -> pd.DataFrame:
    """Add `variant` (the job overrides that are not a sweep cell, only where results hold
    more than one variant; "" otherwise) and `label` (the paper's CAS name, plus the variant
    where there is one)."""
    df = df.copy()
    if "overrides" in df:
        tokens = df["overrides"].map(_variant_tokens)
        distinct = sorted(set(tokens))
        if len(distinct) > 1:
            common = set.intersection(*(set(t) for t in distinct))
            df["variant"] = [" ".join(t for t in ts if t not in common) for ts in tokens]
            if verbose:
                print(f"[note] {len(distinct)} variants of the study in these results "
                      f"(grouped separately): {sorted(set(df['variant']))}")
        else:
            df["variant"] = ""
    else:
        df["variant"] = ""
    df = _distinguish(df, DISTINGUISH, verbose)
    # the authors' simulator mode is a variant of its own, marked CASIM in the label
    df["mode"] = sim_mode(df)
    casim = df["mode"] == CASIM_MODE
    df.loc[casim, "variant"] = ("CASIM " + df.loc[casim, "variant"]).str.strip()
    df["label"] = [cas_label(c) + (f" [{v}]" if v else "") for c, v in
                   zip(df["cas"], df["variant"], strict=True)]
    return df


def training_logs(*dirs, verbose: bool = True) -> pd.DataFrame:
    """Every training log (`*.log.csv`, or a parquet with step/episode_return columns) under
    the folders `dirs`, with a `run` column: the encoding and training length read from the
    artifact's key (`<hash>.pt.json`) when it is there, else the file name."""
    frames = []
    seen = set()
    for d in dirs:
        if d is None:
            continue
        d = resolve(d)
        if not d.exists():
            continue
        files = [d] if d.is_file() else sorted(d.rglob("*.log.csv")) + sorted(d.rglob("*.parquet"))
        for p in files:
            if p.resolve() in seen:
                continue
            seen.add(p.resolve())
            try:
                df = pd.read_csv(p) if p.suffix == ".csv" else pd.read_parquet(p)
            except Exception as err:
                if verbose:
                    print(f"[warn] cannot read {p}: {err}")
                continue
            if kind_of(df) != "training" or df.empty:
                continue
            frames.append(df.assign(run=_training_run_label(p), path=str(p)))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _training_run_label(p: Path) -> str:
    stem = p.name.split(".")[0]
    key_file = p.with_name(f"{stem}.pt.json")
    label = stem
    if key_file.exists():
        try:
            key = json.loads(key_file.read_text())
            corr = key.get("correction", {})
            enc = corr.get("encoding", "?")
            steps = corr.get("dqn", {}).get("total_steps")
            label = f"{enc} ({stem[:6]}, {int(steps):,} steps)" if steps else f"{enc} ({stem[:6]})"
        except Exception:
            pass
    partial = p.with_name(f"{stem}.partial.pt")
    if partial.exists():
        label += " [in progress]"
    return label


def add_d_tv(df: pd.DataFrame, reference: str = "nocas") -> pd.DataFrame:
    """`d_tv` per airspace row: the total variation (`dac.sim.metrics.total_variation`, half the
    L1 distance) between its normalised encounter distribution and the reference CAS's at
    the same rate, duration and seed (same variant where the reference has it; else the
    reference's mean distribution at that rate and duration). NaN without a reference.
    The one D_TV of the study: the notebooks, `dac.report` and `dac.analysis.results` use it."""
    if "variant" not in df:
        df = add_labels(df, verbose=False)
    out = df.copy()
    bins = [b for b in ENCOUNTER_BINS if b in df]
    if len(bins) != len(ENCOUNTER_BINS):
        out["d_tv"] = np.nan
        return out
    dur = out["duration_s"] if "duration_s" in out else pd.Series(np.nan, index=out.index)
    out = out.assign(dtv_duration=dur.fillna(-1.0))
    ref = out[out["cas"] == reference]

    def norm(a):
        a = np.asarray(a, dtype=float)
        s = a.sum(axis=-1, keepdims=True)
        return np.divide(a, s, out=np.full_like(a, np.nan), where=s > 0)

    by_key = {(r.rate, r.dtv_duration, r.seed, r.variant): v for r, v in
              zip(ref.itertuples(), norm(ref[bins].to_numpy(float)), strict=True)}
    by_seed: dict = {}
    by_rate: dict = {}
    for (rate, d, seed, _), v in by_key.items():
        by_seed.setdefault((rate, d, seed), []).append(v)
        by_rate.setdefault((rate, d), []).append(v)
    d_tv = []
    for r, p in zip(out.itertuples(), norm(out[bins].to_numpy(float)), strict=True):
        q = by_key.get((r.rate, r.dtv_duration, r.seed, r.variant))
        if q is None and len(by_seed.get((r.rate, r.dtv_duration, r.seed), [])) == 1:
            q = by_seed[(r.rate, r.dtv_duration, r.seed)][0]
        if q is None and (r.rate, r.dtv_duration) in by_rate:
            q = np.nanmean(by_rate[(r.rate, r.dtv_duration)], axis=0)
        d_tv.append(total_variation(p, q) if q is not None else np.nan)
    out["d_tv"] = d_tv
    return out.drop(columns="dtv_duration")


AIRSPACE_VALUES = ("nmac_paper", "nmac_events_per_fh", "route_len_norm", "d_tv", "alert_frac",
                   "alerts_dropped_frac", "mean_airborne", "flights_arrived")


def airspace_summary(df: pd.DataFrame, values=AIRSPACE_VALUES) -> pd.DataFrame:
    """Mean and s.e. over seeds per (cas, label, rate): `<value>`, `<value>_se`, `seeds`,
    and the mean encounter distribution (enc_* columns)."""
    if "d_tv" not in df:
        df = add_d_tv(df)
    rows = []
    for (cas, label, rate), g in df.groupby(["cas", "label", "rate"], sort=False):
        row = {"cas": cas, "label": label, "rate": rate, "seeds": g["seed"].nunique()}
        if "mode" in g:
            row["mode"] = g["mode"].iloc[0]
        for v in values:
            if v in g:
                row[v], row[f"{v}_se"] = mean_se(g[v])
        for b in ENCOUNTER_BINS:
            if b in g:
                row[b] = float(g[b].mean())
        rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    out["_o"] = out["cas"].map(cas_sort_key)
    return out.sort_values(["_o", "label", "rate"]).drop(columns="_o").reset_index(drop=True)


def pooled_proportion(g: pd.DataFrame, p: str, n: str) -> tuple[float, float]:
    """A proportion pooled over rows with `n` trials each, and its binomial s.e."""
    trials = g[n].to_numpy(float)
    total = trials.sum()
    if total <= 0:
        return float("nan"), float("nan")
    pp = float((g[p].to_numpy(float) * trials).sum() / total)
    return pp, float(np.sqrt(max(pp * (1 - pp), 0.0) / total))


def pareto_mask(x, y) -> np.ndarray:
    """Points not dominated (lower x and lower y are better)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.ones(x.size, bool)
    for i in range(x.size):
        keep[i] = not np.any((x <= x[i]) & (y <= y[i]) & ((x < x[i]) | (y < y[i])))
    return keep


def network_spread(df: pd.DataFrame, value: str = "nmac_paper") -> pd.DataFrame:
    """Variance decomposition of a corrected CAS's `value` over trained networks
    (`train_seed`) x traffic seeds (`seed`), per (cas, rate): a two-way crossed random-effects
    ANOVA without replication. Columns: networks, seeds, mean, se (over every row), se_networks
    (s.e. of the network means), se_traffic (of the traffic-seed means), var_networks and
    var_traffic (the variance components, >= 0), var_residual, and `dominant`."""
    rows = []
    if "train_seed" not in df:
        return pd.DataFrame(rows)
    d = df[df["train_seed"].notna()]
    for (cas, rate), g in d.groupby(["cas", "rate"], sort=True):
        x = g.pivot_table(index="train_seed", columns="seed", values=value, aggfunc="mean")
        x = x.dropna(axis=1).to_numpy(float)
        n_net, n_seed = x.shape
        mean, se = mean_se(x.ravel())
        row = {"cas": cas, "rate": rate, "networks": n_net, "seeds": n_seed, "mean": mean,
               "se": se}
        if n_net > 1 and n_seed > 1:
            net_means, seed_means = x.mean(axis=1), x.mean(axis=0)
            resid = x - net_means[:, None] - seed_means[None, :] + x.mean()
            ms_net = n_seed * net_means.var(ddof=1)
            ms_seed = n_net * seed_means.var(ddof=1)
            ms_res = (resid**2).sum() / ((n_net - 1) * (n_seed - 1))
            row.update(se_networks=float(net_means.std(ddof=1) / np.sqrt(n_net)),
                       se_traffic=float(seed_means.std(ddof=1) / np.sqrt(n_seed)),
                       var_networks=max(0.0, (ms_net - ms_res) / n_seed),
                       var_traffic=max(0.0, (ms_seed - ms_res) / n_net),
                       var_residual=float(ms_res))
            row["dominant"] = ("networks" if row["var_networks"] > row["var_traffic"]
                               else "traffic")
        rows.append(row)
    return pd.DataFrame(rows)


def load_timeseries(path, query: str | None = None, strict: bool = True) -> pd.DataFrame:
    """Every airspace run's time series under `path` (`<sim>_timeseries.parquet` beside its
    row, `dac.sim.record.SERIES_COLUMNS` plus cas, rate, seed and the config columns), with
    `path`, `label` and `variant` columns; the w_c selection runs are left out. Errors as
    `load_kind` (a missing folder, or one without any time series, raises ResultsError)."""
    pattern = "**/*" + results.SERIES_SUFFIX
    frames = [df for p, df in results.read_results(resolve(path), pattern, strict=strict)
              if not df.empty and not is_selection_run(p)]
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    if query:
        df = df.query(query)
    return add_labels(df, verbose=False)
