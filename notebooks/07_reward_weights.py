# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Reward weights: the safety-efficiency trade-off of the pairwise reward
#
# From the reward-weight grid (`python -m dac.run -m experiment=reward_grid`, airspace runs;
# its alerts and slices with `sim=alerts,slices rate=40 seed=0`) and the Optuna searches
# (`python -m dac.run -m hydra/sweeper=optuna experiment=reward_search`, their
# `trials.parquet`):
#
# - **Figure "reward_tradeoff"**: NMAC rate vs normalised route length, per CAS and take-off
#   rate: every grid point (mean ± s.e. over seeds, labelled `w_rho/w_conflict`), the paper's
#   weights (3, 50, 500, 7000) as a star, the grid's non-dominated points joined; the Optuna
#   trials, their Pareto front and their trial 0 (the paper's weights under the search's own
#   seeds and duration) where a search ran for that CAS and rate.
# - **Table "reward_dominance"**: which weight settings dominate the paper's (lower or equal
#   NMAC rate and route length, one strictly), where, and by how much.
# - **Figure "reward_grid_heatmaps"**: NMAC rate, route length and alert fraction over the
#   (w_rho, w_conflict) grid.
# - **Figure "reward_alert_frequency"**: alert frequency vs number of intruders per weight
#   setting (`sim=alerts`).
# - **Figure "reward_slices"**: policy slices for the paper's weights and two contrasting
#   ones (`sim=slices`).
#
# Weights are read from the config stored in each result file. Runs with a `search` block
# (the search's own trial jobs) appear through their trial table only. The grid and the
# search may use different seeds and durations: each is compared with the paper's weights
# under its own settings.

# %% tags=["parameters"]
import os

RESULTS = os.environ.get("DAC_RESULTS", "outputs/multirun")
FIGURES = os.environ.get("DAC_FIGURES", "outputs/figures")
QUERY = os.environ.get("DAC_QUERY") or None  # pandas query on the result rows, or None
PAPER_WEIGHTS = {"w_a": 3.0, "w_conflict": 50.0, "w_rho": 500.0, "w_nmac": 7000.0}
CONTRAST = None  # two weight settings for the slices, e.g. [(250, 25), (1000, 100)] as
#                  (w_rho, w_conflict); None: the two grid corners farthest from the paper's

# %%
# ruff: noqa: E402 (the imports follow the parameters cell)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Markdown, display
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from dac.analysis import plotting, results
from dac.analysis import summary as analysis

plotting.setup_plots()
WEIGHTS = ("w_a", "w_conflict", "w_rho", "w_nmac")
_configs: dict = {}


def run_settings(path) -> dict:
    """Weights, mdp name, duration and whether it is a search job, from a file's config."""
    if path not in _configs:
        cfg = results.read_config(path)
        out = {w: np.nan for w in WEIGHTS} | {"mdp": "", "search": False}
        if cfg is not None:
            reward = cfg.get("mdp", {}).get("reward", {})
            out.update({w: float(reward[w]) for w in WEIGHTS if w in reward})
            out["mdp"] = str(cfg.get("mdp", {}).get("name", ""))
            out["search"] = cfg.get("search") is not None
        _configs[path] = out
    return _configs[path]


def with_settings(df: pd.DataFrame) -> pd.DataFrame:
    if df.empty:
        return df
    s = pd.DataFrame([run_settings(p) for p in df["path"]], index=df.index)
    df = pd.concat([df.drop(columns=[c for c in s.columns if c in df]), s], axis=1)
    df = df[~df["search"] & df[list(WEIGHTS)].notna().all(axis=1)].copy()
    df["is_paper"] = np.all([np.isclose(df[w], v) for w, v in PAPER_WEIGHTS.items()], axis=0)
    df["setting"] = [f"{r:g}/{c:g}" + ("" if (a, n) == (PAPER_WEIGHTS["w_a"],
                                                       PAPER_WEIGHTS["w_nmac"])
                                        else f" (w_a {a:g}, w_nmac {n:g})")
                     for r, c, a, n in zip(df["w_rho"], df["w_conflict"], df["w_a"],
                                           df["w_nmac"], strict=True)]
    # the authors' simulator mode (README "Why the paper's low-density numbers differ") is
    # compared with the paper's weights in the same mode, never pooled with ours
    df["mode"] = df["mode"] if "mode" in df else "default"
    casim = df["mode"] == analysis.CASIM_MODE
    df.loc[casim, "setting"] = df.loc[casim, "setting"] + " [CASIM]"
    return df


air = with_settings(analysis.load_kind(RESULTS, "airspace", QUERY, verbose=False))
alerts = with_settings(analysis.load_kind(RESULTS, "alerts", QUERY, verbose=False))
slices = with_settings(analysis.load_kind(RESULTS, "slices", QUERY, verbose=False))
trial_files = sorted(analysis.resolve(RESULTS).rglob("trials.parquet")) \
    if analysis.resolve(RESULTS).is_dir() else []
trials = pd.concat([pd.read_parquet(p).assign(path=str(p)) for p in trial_files],
                   ignore_index=True) if trial_files else pd.DataFrame()
if not air.empty:
    air = air[air["cas"] != "nocas"]
    # a weight setting is a variant only if more than one exists for that CAS and rate
    n_set = air.groupby(["cas", "rate", "mdp"])["setting"].transform("nunique")
    air = air[n_set > 1]
if air.empty and trials.empty:
    plotting.skip(f"no reward-weight grid or search results under {analysis.resolve(RESULTS)}: "
                "figures 'reward_tradeoff', 'reward_grid_heatmaps' and table "
                "'reward_dominance' skipped (run: python -m dac.run -m experiment=reward_grid)")
else:
    print(f"grid: {len(air)} airspace runs, {air['setting'].nunique() if len(air) else 0} "
          f"weight settings; search: {len(trials)} trials in {len(trial_files)} studies")

# %% [markdown]
# ## Grid summary and the comparison with the paper's weights

# %%
KEYS = ["cas", "rate", "mdp", "duration_s", "mode", *WEIGHTS, "setting", "is_paper"]
VALUES = ("nmac_paper", "route_len_norm", "alert_frac", "nmac_events_per_fh")


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for key, g in df.groupby(KEYS, sort=True):
        row = dict(zip(KEYS, key, strict=True)) | {"seeds": g["seed"].nunique()}
        for v in VALUES:
            if v in g:
                row[v], row[f"{v}_se"] = analysis.mean_se(g[v])
        rows.append(row)
    return pd.DataFrame(rows)


def dominates(a_x, a_y, b_x, b_y) -> bool:
    """Point a dominates point b (both objectives minimised)."""
    return bool(a_x <= b_x and a_y <= b_y and (a_x < b_x or a_y < b_y))


grid = summarise(air) if not air.empty else pd.DataFrame()
dominance = []
if not grid.empty:
    grid["pareto"] = False
    grid["dominates_paper"] = False
    for _, idx in grid.groupby(["cas", "rate", "mdp", "duration_s", "mode"]).groups.items():
        g = grid.loc[idx]
        grid.loc[idx, "pareto"] = analysis.pareto_mask(g["route_len_norm"], g["nmac_paper"])
        ref = g[g["is_paper"]]
        if ref.empty:
            continue
        p = ref.iloc[0]
        for i, r in g[~g["is_paper"]].iterrows():
            if dominates(r.route_len_norm, r.nmac_paper, p.route_len_norm, p.nmac_paper):
                grid.loc[i, "dominates_paper"] = True
                se_n = np.hypot(r.nmac_paper_se, p.nmac_paper_se)
                se_r = np.hypot(r.route_len_norm_se, p.route_len_norm_se)
                dominance.append({
                    "source": "grid" + (" [CASIM]" if r["mode"] == analysis.CASIM_MODE else ""),
                    "cas": r.cas, "rate": r.rate, "mdp": r.mdp,
                    "duration_s": r.duration_s, "seeds": r.seeds, "setting": r.setting,
                    "nmac": r.nmac_paper, "nmac_paper_weights": p.nmac_paper,
                    "d_nmac_pct": 100 * (r.nmac_paper / p.nmac_paper - 1),
                    "d_nmac_z": (r.nmac_paper - p.nmac_paper) / se_n if se_n > 0 else np.nan,
                    "route": r.route_len_norm, "route_paper_weights": p.route_len_norm,
                    "d_route_pct": 100 * (r.route_len_norm / p.route_len_norm - 1),
                    "d_route_z": ((r.route_len_norm - p.route_len_norm) / se_r
                                  if se_r > 0 else np.nan)})
    cols = [c for c in ["cas", "rate", "mdp", "duration_s", "mode", "setting", "seeds",
                        "nmac_paper",
                        "nmac_paper_se", "route_len_norm", "route_len_norm_se", "alert_frac",
                        "alert_frac_se", "pareto", "dominates_paper", *WEIGHTS] if c in grid]
    plotting.save_table(grid[cols], "reward_grid", FIGURES)

if not trials.empty:
    for (study, cas, rate), t in trials.groupby(["study", "cas", "rate"]):
        ok = t[t["state"] == "COMPLETE"]
        ref = ok[np.all([np.isclose(ok[w], v) for w, v in PAPER_WEIGHTS.items() if w in ok],
                        axis=0)]
        if ref.empty:
            continue
        p = ref.iloc[0]
        for _, r in ok.drop(ref.index).iterrows():
            if dominates(r.route_len_norm_mean, r.nmac_paper_mean, p.route_len_norm_mean,
                         p.nmac_paper_mean):
                dominance.append({
                    "source": f"search {study} (trial {int(r.trial)})", "cas": cas,
                    "rate": rate, "mdp": "", "duration_s": r.get("duration_s", np.nan),
                    "seeds": int(r.n_seeds), "setting": f"{r.w_rho:.4g}/{r.w_conflict:.4g}",
                    "nmac": r.nmac_paper_mean, "nmac_paper_weights": p.nmac_paper_mean,
                    "d_nmac_pct": 100 * (r.nmac_paper_mean / p.nmac_paper_mean - 1),
                    "d_nmac_z": np.nan, "route": r.route_len_norm_mean,
                    "route_paper_weights": p.route_len_norm_mean,
                    "d_route_pct": 100 * (r.route_len_norm_mean / p.route_len_norm_mean - 1),
                    "d_route_z": np.nan})
    plotting.save_table(trials.drop(columns=["path"]), "reward_trials", FIGURES)

def zfmt(z) -> str:
    return f", z {z:+.1f}" if np.isfinite(z) else ""


if not (grid.empty and trials.empty):
    dom = pd.DataFrame(dominance)
    md = ["Weight settings (`w_rho/w_conflict`; w_a 3 and w_nmac 7000 unless noted) that "
          "dominate the paper's (3, 50, 500, 7000): NMAC rate (paper's definition, ×10⁻³ per "
          "flight hour) and normalised route length both lower or equal, one strictly. "
          "Δ in % of the paper's weights' value under the same settings; z = Δ / s.e. of the "
          "difference (grid: s.e. over seeds; the search's trials have one mean each). "
          "A |z| below 2 is within the seed noise; no z: one seed or one trial mean."]
    if dom.empty:
        md.append("\nNo setting dominates the paper's weights in these results.")
    else:
        dom = dom.sort_values(["cas", "rate", "source", "d_nmac_pct"])
        show = dom.assign(**{
            "NMAC": [f"{a:.3g} vs {b:.3g} ({d:+.0f}%{zfmt(z)})" for a, b, d, z in
                     zip(dom.nmac, dom.nmac_paper_weights, dom.d_nmac_pct, dom.d_nmac_z,
                         strict=True)],
            "route": [f"{a:.3f} vs {b:.3f} ({d:+.1f}%{zfmt(z)})" for a, b, d, z in
                      zip(dom.route, dom.route_paper_weights, dom.d_route_pct, dom.d_route_z,
                          strict=True)]})
        md += ["", plotting.to_markdown(show[["cas", "rate", "source", "seeds", "duration_s",
                                            "setting", "NMAC", "route"]])]
    markdown = "\n".join(md)
    plotting.save_table(dom, "reward_dominance", FIGURES, markdown)
    display(Markdown(markdown))

# %% [markdown]
# ## Figure "reward_tradeoff"

# %%
# one row of panels per CAS and simulator mode (the search runs in ours), one column per rate
panels = sorted({(c, r, m) for c, r, m in zip(grid.get("cas", []), grid.get("rate", []),
                                              grid.get("mode", []), strict=True)}
                | {(c, r, "default") for c, r in zip(trials.get("cas", []),
                                                     trials.get("rate", []), strict=True)},
                key=lambda crm: (plotting.cas_sort_key(crm[0]), crm[2] != "default", crm[1]))
if panels:
    row_keys = list(dict.fromkeys((c, m) for c, _, m in panels))
    rates = sorted({r for _, r, _ in panels})
    fig, axes = plt.subplots(len(row_keys), len(rates), squeeze=False,
                             figsize=(5.6 * len(rates), 4.6 * len(row_keys)))
    for i, (cas, mode) in enumerate(row_keys):
        for j, rate in enumerate(rates):
            ax = axes[i, j]
            color = plotting.CAS_COLORS.get(cas, "0.3")
            g = grid[(grid["cas"] == cas) & (grid["rate"] == rate)
                     & (grid["mode"] == mode)] if len(grid) else grid
            t = trials[(trials["cas"] == cas) & (trials["rate"] == rate)] \
                if len(trials) and mode == "default" else trials.iloc[0:0]
            if g.empty and t.empty:
                ax.set_visible(False)
                continue
            if len(t):
                ok = t[t["state"] == "COMPLETE"]
                ax.plot(ok["route_len_norm_mean"], ok["nmac_paper_mean"], "o", ms=4,
                        color="0.55", alpha=0.8, zorder=2)
                front = ok[ok["pareto"]].sort_values("route_len_norm_mean")
                ax.plot(front["route_len_norm_mean"], front["nmac_paper_mean"], "-o", ms=5,
                        color="#ff7f0e", lw=1.5, zorder=3)
                t0 = ok[ok["trial"] == ok["trial"].min()]
                ax.plot(t0["route_len_norm_mean"], t0["nmac_paper_mean"], "*", ms=15,
                        mfc="white", mec="#ff7f0e", mew=1.5, zorder=4)
            if len(g):
                ax.errorbar(g["route_len_norm"], g["nmac_paper"],
                            xerr=g["route_len_norm_se"].fillna(0),
                            yerr=g["nmac_paper_se"].fillna(0), fmt="o", color=color, ms=6,
                            capsize=2, zorder=3)
                front = g[g["pareto"]].sort_values("route_len_norm")
                ax.plot(front["route_len_norm"], front["nmac_paper"], "--", color=color,
                        lw=1.2, zorder=2)
                for r in g.itertuples():
                    ax.annotate(r.setting, (r.route_len_norm, r.nmac_paper), fontsize=7.5,
                                xytext=(4, 3), textcoords="offset points", color="0.25")
                p = g[g["is_paper"]]
                ax.plot(p["route_len_norm"], p["nmac_paper"], "*", ms=16, color="black",
                        zorder=5)
            ys = pd.concat([g.get("nmac_paper", pd.Series(dtype=float)),
                            t.get("nmac_paper_mean", pd.Series(dtype=float))]).dropna()
            if len(ys) and ys.min() > 0 and ys.max() / ys.min() > 8:  # gridlocked points
                ax.set_yscale("log")
                ax.set_xscale("log")
            where = " [CASIM]" if mode == analysis.CASIM_MODE else ""
            ax.set_title(f"{plotting.cas_label(cas)}{where}, take-off rate {rate:g}")
            ax.set_xlabel("Normalized route length")
            ax.set_ylabel("NMAC / flight hour (×10⁻³)")
    handles = [Line2D([], [], color="0.3", marker="o", ls="none", label="grid (± s.e.)"),
               Line2D([], [], color="0.3", ls="--", label="grid, non-dominated"),
               Line2D([], [], color="black", marker="*", ms=14, ls="none",
                      label="paper's weights (grid)"),
               Line2D([], [], color="0.55", marker="o", ms=4, ls="none", label="Optuna trials"),
               Line2D([], [], color="#ff7f0e", marker="o", ms=5, label="Optuna Pareto front"),
               Line2D([], [], color="#ff7f0e", marker="*", ms=14, mfc="white", ls="none",
                      label="paper's weights (search)")]
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Reward weights (labels w_rho/w_conflict): safety vs efficiency")
    fig.tight_layout()
    plotting.save_figure(fig, "reward_tradeoff", FIGURES)

# %% [markdown]
# ## Figure "reward_grid_heatmaps": the grid's metrics over (w_rho, w_conflict)

# %%
if not grid.empty:
    held = grid[np.isclose(grid["w_a"], PAPER_WEIGHTS["w_a"])
                & np.isclose(grid["w_nmac"], PAPER_WEIGHTS["w_nmac"])]
    cells = sorted({(c, r, m) for c, r, m in zip(held["cas"], held["rate"], held["mode"],
                                                 strict=True)},
                   key=lambda crm: (plotting.cas_sort_key(crm[0]), crm[2] != "default", crm[1]))
    metrics = [("nmac_paper", "NMAC / fh (×10⁻³)", "Reds"),
               ("route_len_norm", "route length", "Blues"),
               ("alert_frac", "alert fraction", "Greens")]
    fig, axes = plt.subplots(len(cells), 3, figsize=(13, 3.3 * len(cells)), squeeze=False)
    for i, (cas, rate, mode) in enumerate(cells):
        g = held[(held["cas"] == cas) & (held["rate"] == rate) & (held["mode"] == mode)]
        where = " [CASIM]" if mode == analysis.CASIM_MODE else ""
        for j, (m, title, cmap) in enumerate(metrics):
            ax = axes[i, j]
            tab = g.pivot_table(index="w_conflict", columns="w_rho", values=m, aggfunc="mean")
            ax.imshow(tab.to_numpy(float), cmap=cmap, origin="lower", aspect="auto")
            for (yy, xx), v in np.ndenumerate(tab.to_numpy(float)):
                if np.isfinite(v):
                    paper = (tab.columns[xx] == PAPER_WEIGHTS["w_rho"]
                             and tab.index[yy] == PAPER_WEIGHTS["w_conflict"])
                    ax.text(xx, yy, f"{v:.3g}", ha="center", va="center", fontsize=9,
                            weight="bold" if paper else "normal",
                            bbox=dict(fc="white", ec="black" if paper else "none",
                                      lw=1.0, alpha=0.75, pad=0.2))
            ax.set_xticks(range(len(tab.columns)), [f"{v:g}" for v in tab.columns])
            ax.set_yticks(range(len(tab.index)), [f"{v:g}" for v in tab.index])
            ax.set_xlabel("w_rho")
            ax.set_ylabel("w_conflict")
            ax.grid(False)
            ax.set_title(f"{plotting.cas_label(cas)}{where}, rate {rate:g}: {title}",
                         fontsize=10)
    fig.suptitle("Reward-weight grid (boxed: the paper's weights)")
    fig.tight_layout()
    plotting.save_figure(fig, "reward_grid_heatmaps", FIGURES)

# %% [markdown]
# ## Figure "reward_alert_frequency": alerts per weight setting

# %%
if alerts.empty or alerts.groupby("cas")["setting"].nunique().max() < 2:
    plotting.skip("no alerts results over several weight settings: figure "
                "'reward_alert_frequency' skipped (run: python -m dac.run -m "
                "experiment=reward_grid sim=alerts,slices rate=40 seed=0)")
else:
    a = alerts[alerts["cas"] != "nocas"]
    cas_list = sorted(a["cas"].unique(), key=plotting.cas_sort_key)
    fig, axes = plt.subplots(1, len(cas_list), figsize=(5.8 * len(cas_list), 4.3),
                             squeeze=False, sharey=True)
    settings = sorted(a["setting"].unique(), key=lambda s: [float(x) for x in
                                                            s.split(" ")[0].split("/")])
    colors = dict(zip(settings, plt.get_cmap("viridis")(np.linspace(0, 0.9, len(settings))),
                      strict=True))
    for ax, cas in zip(axes[0], cas_list, strict=True):
        for s in settings:
            g = a[(a["cas"] == cas) & (a["setting"] == s)]
            if g.empty:
                continue
            m = g.groupby("n_intruders")["alert_freq"].mean()
            paper = bool(g["is_paper"].iloc[0])
            ax.plot(m.index, m.to_numpy(), marker="o", ms=4,
                    color="black" if paper else colors[s], lw=2.6 if paper else 1.2,
                    label=s + (" (paper)" if paper else ""), zorder=3 if paper else 2)
        ax.set_title(plotting.cas_label(cas))
        ax.set_xlabel("Number of intruders")
        ax.set_ylim(0, 1)
    axes[0, 0].set_ylabel("Alert frequency")
    axes[0, -1].legend(title="w_rho/w_conflict", loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle("Alert frequency per weight setting")
    fig.tight_layout()
    plotting.save_figure(fig, "reward_alert_frequency", FIGURES)

# %% [markdown]
# ## Figure "reward_slices": the paper's weights and two contrasting ones

# %%
ADV_COLORS = ["#8b0000", "#f08060", "#f2e394", "#7fb3e6", "#08306b", "#ffffff"]


def contrast_settings(df: pd.DataFrame) -> list:
    """(w_rho, w_conflict) of the two settings farthest below and above the paper's."""
    pts = df[["w_rho", "w_conflict"]].drop_duplicates()
    score = (np.log(pts["w_rho"] / PAPER_WEIGHTS["w_rho"])
             + np.log(pts["w_conflict"] / PAPER_WEIGHTS["w_conflict"]))
    order = pts.assign(score=score).sort_values("score")
    return [tuple(order.iloc[0][["w_rho", "w_conflict"]]),
            tuple(order.iloc[-1][["w_rho", "w_conflict"]])]


if slices.empty or slices.groupby("cas")["setting"].nunique().max() < 2:
    plotting.skip("no slices results over several weight settings: figure 'reward_slices' "
                "skipped (run: python -m dac.run -m experiment=reward_grid sim=alerts,slices "
                "rate=40 seed=0)")
else:
    sl = slices[np.isclose(slices["w_a"], PAPER_WEIGHTS["w_a"])
                & np.isclose(slices["w_nmac"], PAPER_WEIGHTS["w_nmac"])]
    chosen = [(PAPER_WEIGHTS["w_rho"], PAPER_WEIGHTS["w_conflict"])]
    chosen += [tuple(c) for c in (CONTRAST or contrast_settings(sl))]
    cas_list = sorted(sl["cas"].unique(), key=plotting.cas_sort_key)
    cmap, norm = ListedColormap(ADV_COLORS), BoundaryNorm(np.arange(-0.5, 6.5), 6)
    fig, axes = plt.subplots(len(cas_list), len(chosen), squeeze=False, sharex=True,
                             sharey=True, figsize=(3.7 * len(chosen) + 1.5, 3.7 * len(cas_list)))
    for i, cas in enumerate(cas_list):
        for j, (wr, wc) in enumerate(chosen):
            ax = axes[i, j]
            g = sl[(sl["cas"] == cas) & np.isclose(sl["w_rho"], wr)
                   & np.isclose(sl["w_conflict"], wc)]
            if g.empty:
                ax.set_visible(False)
                continue
            tab = g.pivot_table(index="y", columns="x", values="advisory", aggfunc="first")
            ax.pcolormesh(tab.columns, tab.index, tab.to_numpy(float), cmap=cmap, norm=norm,
                          shading="nearest", rasterized=True)
            ax.plot(0, 0, "o", color="black", ms=6)
            ax.set_aspect("equal")
            ax.grid(False)
            which = "paper's" if j == 0 else "contrast"
            ax.set_title(f"{plotting.cas_label(cas)}\nw_rho {wr:g}, w_conflict {wc:g} ({which})",
                         fontsize=9.5)
            if i == len(cas_list) - 1:
                ax.set_xlabel("free intruder x (m)")
            if j == 0:
                ax.set_ylabel("free intruder y (m)")
    handles = [Patch(facecolor=c, edgecolor="0.3", label=n)
               for n, c in zip(plotting.ACTION_NAMES, ADV_COLORS, strict=True)]
    fig.legend(handles=handles, loc="center left", bbox_to_anchor=(1.0, 0.5),
               title="advisory to the ownship")
    fig.suptitle("Policy slices for three weight settings (the encounter of figure 'slices')")
    fig.tight_layout()
    plotting.save_figure(fig, "reward_slices", FIGURES)
