"""Every notebook executes (nbclient, via dac.report) against a results folder and writes its
figures; with an empty results folder each one skips cleanly instead of failing.

THE RESULTS HERE ARE A SYNTHETIC TEST FIXTURE (`write_synthetic_results`), random numbers in
the simulators' parquet schemas: not study results.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

pytest.importorskip("nbclient")
pytest.importorskip("jupytext")

from dac import report  # noqa: E402
from dac.analysis import summary as analysis

CAS = ("nocas", "vicas_multi", "vicas_closest", "corrected_sector", "corrected_closest")
ACTIONS = ("SR", "WR", "MAINTAIN", "WL", "SL", "COC")


def _write(df: pd.DataFrame, path: Path, config_yaml: str | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
    if config_yaml is not None:
        table = table.replace_schema_metadata({b"dac.config": config_yaml.encode()})
    pq.write_table(table, path)


def _cells(sim: str, cas: str, **extra) -> dict:
    over = [f"sim={sim}", f"cas={cas}", *(f"{k}={v}" for k, v in extra.items()),
            "experiment=fixture"]
    return {"choice_sim": sim, "choice_cas": cas, "choice_mdp": "small",
            "overrides": " ".join(over)}


REWARD_SETTINGS = ((500.0, 50.0), (250.0, 25.0), (1000.0, 100.0), (250.0, 100.0))


def write_reward_results(root: Path, rate=10, seeds=(0, 1), casim_offset=None) -> None:
    """FIXTURE: a fake reward-weight grid (airspace, alerts, slices per (w_rho, w_conflict),
    the config with the weights in each file's metadata) and a fake Optuna trial table.
    With `casim_offset`, also the grid's airspace runs in the authors' simulator mode (its
    `casim_*` flags on), their NMAC rate shifted by that offset."""
    rng = np.random.default_rng(13)
    if casim_offset is not None:
        for w_rho, w_conf in REWARD_SETTINGS:
            cfg = ("mdp:\n  name: small\n  reward: {w_a: 3.0, "
                   f"w_conflict: {w_conf:g}, w_rho: {w_rho:g}, w_nmac: 7000.0}}\n")
            extra = {"mdp.reward.w_rho": f"{w_rho:g}", "mdp.reward.w_conflict": f"{w_conf:g}"}
            for seed in seeds:
                row = dict(cas="vicas_multi", rate=rate, seed=seed, duration_s=300.0,
                           nmac_paper=2.0 + 500 / w_rho + casim_offset + seed,
                           nmac_events_per_fh=1.0, alert_frac=0.1, route_len_norm=1.1,
                           flight_hours=20.0, flights_created=200, flights_arrived=150,
                           mean_airborne=50.0, wall_s=1.0, casim_shared_sensor=True,
                           casim_unwrapped_heading_error=True, alerts_dropped_frac=0.4,
                           **dict(zip(analysis.ENCOUNTER_BINS, np.full(6, 1 / 6), strict=True)))
                df = pd.DataFrame([row]).assign(**_cells("airspace", "vicas_multi", rate=rate,
                                                         seed=seed, **extra))
                _write(df, Path(root) / "reward_grid_casim" / f"w{w_rho:g}_{w_conf:g}_{seed}"
                       / "airspace.parquet", cfg + "sim:\n  name: airspace\n")
    root = Path(root) / "reward_grid"
    for w_rho, w_conf in REWARD_SETTINGS:
        cfg = ("mdp:\n  name: small\n  reward: {w_a: 3.0, "
               f"w_conflict: {w_conf:g}, w_rho: {w_rho:g}, w_nmac: 7000.0}}\n")
        extra = {"mdp.reward.w_rho": f"{w_rho:g}", "mdp.reward.w_conflict": f"{w_conf:g}"}
        tag = ",".join(f"{k}={v}" for k, v in extra.items())
        for k, c in enumerate(("vicas_multi", "vicas_closest")):
            for seed in seeds:
                row = dict(cas=c, rate=rate, seed=seed, duration_s=300.0,
                           nmac_paper=2.0 + 500 / w_rho + 0.5 * k + rng.normal(0, 0.1),
                           nmac_events_per_fh=1.0, alert_frac=0.1 + w_conf / 500,
                           route_len_norm=1.05 + w_rho / 5000 + rng.normal(0, 0.005),
                           flight_hours=20.0, flights_created=200, flights_arrived=150,
                           mean_airborne=50.0, wall_s=1.0,
                           **dict(zip(analysis.ENCOUNTER_BINS, np.full(6, 1 / 6), strict=True)))
                df = pd.DataFrame([row]).assign(**_cells("airspace", c, rate=rate, seed=seed,
                                                         **extra))
                _write(df, root / f"cas={c},{tag},seed={seed}" / "airspace.parquet",
                       cfg + "sim:\n  name: airspace\n")
            ks = (1, 2, 4)
            df = pd.DataFrame(dict(cas=c, n_intruders=ks, seed=0, samples=200,
                                   alert_freq=[min(1.0, 0.1 * kk + w_conf / 1000) for kk in ks],
                                   alert_freq_se=0.01, wall_s=0.1))
            _write(df.assign(**_cells("alerts", c, **extra)),
                   root / f"cas={c},{tag},sim=alerts" / "alerts.parquet",
                   cfg + "sim:\n  name: alerts\n")
            g = np.linspace(-1000, 1000, 11)
            gx, gy = np.meshgrid(g, g)
            adv = np.where(np.hypot(gx, gy) < w_rho / 2, 1 + k, 5).ravel()
            df = pd.DataFrame(dict(cas=c, x=gx.ravel(), y=gy.ravel(), advisory=adv,
                                   action=np.asarray(ACTIONS)[adv]))
            _write(df.assign(**_cells("slices", c, **extra)),
                   root / f"cas={c},{tag},sim=slices" / "slices.parquet",
                   cfg + "sim:\n  name: slices\n")
    n = 6
    w_rho = np.r_[500.0, rng.uniform(100, 2500, n - 1)]
    w_conf = np.r_[50.0, rng.uniform(5, 500, n - 1)]
    trials = pd.DataFrame(dict(
        trial=np.arange(n), state=["COMPLETE"] * (n - 1) + ["FAIL"],
        nmac_paper_mean=2.0 + 500 / w_rho, route_len_norm_mean=1.05 + w_rho / 5000,
        cas="vicas_multi", rate=rate, duration_s=300.0, w_a=3.0, w_conflict=w_conf,
        w_nmac=7000.0, w_rho=w_rho, seeds="0,1", n_seeds=2, trial_wall_s=10.0,
        datetime_start="", datetime_complete="", study=f"reward_search/vicas_multi_rate{rate}"))
    trials["pareto"] = [True] * (n - 1) + [False]
    _write(trials, Path(root).parent / "reward_search" / f"vicas_multi_rate{rate}"
           / "trials.parquet")


def write_synthetic_results(root: Path, cas=CAS, rates=(5, 40), seeds=(0, 1),
                            reward: bool = True) -> Path:
    """FIXTURE: fake parquet files in the layout and schemas `python -m dac.run` writes
    (one per job, in `<root>/<sim>/<override_dirname>/`), and a fake training log; with
    `reward`, also a fake reward-weight grid and trial table (`write_reward_results`)."""
    rng = np.random.default_rng(0)
    root = Path(root)
    for c in cas:
        k = list(CAS).index(c)
        for rate in rates:
            for seed in seeds:
                enc = rng.dirichlet(np.linspace(6, 1, 6) * (1 + 4 * (rate < 20)))
                row = dict(cas=c, rate=rate, seed=seed, duration_s=300.0,
                           nmac_paper=rate * (1.5 - 0.2 * k) + rng.normal(0, 0.3),
                           nmac_events_per_fh=rate * 0.1 + rng.normal(0, 0.01),
                           route_len_norm=1.0 if c == "nocas" else 1.05 + 0.02 * k * rate / 5,
                           alert_frac=0.0 if c == "nocas" else 0.1 * k,
                           flight_hours=20.0, flights_created=200, flights_arrived=150,
                           mean_airborne=50.0, **{b: f for b, f in zip(
                               analysis.ENCOUNTER_BINS, enc, strict=True)}, wall_s=1.0)
                df = pd.DataFrame([row]).assign(**_cells("airspace", c, rate=rate, seed=seed))
                _write(df, root / "airspace" / f"cas={c},rate={rate},seed={seed}"
                       / "airspace.parquet")
                t = np.arange(10.0, 301.0, 10.0)   # a fake time series beside the row
                ts = pd.DataFrame(dict(time_s=t, airborne=40 + k * t / 30, takeoffs=t,
                                       arrivals=t / 2, alerting=k * t / 60,
                                       nmac_pair_steps=rate * t / 100, locked_pairs=k,
                                       mean_dest_dist_m=3000.0, cas=c, rate=rate, seed=seed))
                _write(ts.assign(**_cells("airspace", c, rate=rate, seed=seed)),
                       root / "airspace" / f"cas={c},rate={rate},seed={seed}"
                       / "airspace_timeseries.parquet")
        ns = (2, 3, 4)
        p = np.clip([0.01 * n * (5 - k) for n in ns], 0, 1)
        df = pd.DataFrame(dict(cas=c, n_aircraft=ns, seed=0, episodes=100, p_nmac=p,
                               p_nmac_se=np.sqrt(p * (1 - p) / 100),
                               severity_mean=[0.2 + 0.01 * k, np.nan, 0.3],
                               v_closing_ratio=[0.9 - 0.05 * n for n in ns],
                               resolution_time_s=[100.0, 120.0, 130.0], wall_s=1.0))
        _write(df.assign(**_cells("stress", c)), root / "stress" / f"cas={c}" / "stress.parquet")
        if c == "nocas":
            continue  # (alerts, slices, trajectories: only the CAS that alert)
        ks = (1, 2, 4)
        f = [min(1.0, 0.1 * kk * (1 + 0.2 * k)) for kk in ks]
        df = pd.DataFrame(dict(cas=c, n_intruders=ks, seed=0, samples=200, alert_freq=f,
                               alert_freq_se=0.01, wall_s=0.1))
        _write(df.assign(**_cells("alerts", c)), root / "alerts" / f"cas={c}" / "alerts.parquet")
        g = np.linspace(-1000, 1000, 11)
        gx, gy = np.meshgrid(g, g)
        adv = ((np.hypot(gx, gy) < 400 + 50 * k) * rng.integers(0, 5, gx.shape)
               + (np.hypot(gx, gy) >= 400 + 50 * k) * 5).ravel()
        df = pd.DataFrame(dict(cas=c, x=gx.ravel(), y=gy.ravel(), advisory=adv,
                               action=np.asarray(ACTIONS)[adv]))
        slices_cfg = ("sim:\n  name: slices\n  ownship: {x: 0.0, y: 0.0, heading_deg: 90.0}\n"
                      "  intruders:\n  - {x: 600.0, y: 400.0, heading_deg: 180.0}\n"
                      "  - {x: -500.0, y: 600.0, heading_deg: 0.0}\n"
                      "  free_intruder_heading_deg: 270.0\n")
        _write(df.assign(**_cells("slices", c)), root / "slices" / f"cas={c}" / "slices.parquet",
               slices_cfg)
    for c in cas:  # trajectories, No CAS included (its NMAC is the point of the figure)
        t = np.arange(0, 81, 1.0)
        rows = []
        for a, ang in enumerate((0.0, 2.1, 4.2)):
            bend = 0.0 if c == "nocas" else 0.3 * np.sin(t / 80 * np.pi)
            r = 2000 - 50 * t
            rows.append(pd.DataFrame(dict(t=t, aircraft=a, x=r * np.cos(ang + bend),
                                          y=r * np.sin(ang + bend), heading_deg=0.0,
                                          advisory=np.where(t > 0, 5 if c == "nocas" else 1, -1),
                                          arrived=False)))
        df = pd.concat(rows, ignore_index=True)
        df.insert(0, "cas", c)
        df["action"] = [ACTIONS[v] if v >= 0 else "" for v in df["advisory"]]
        df["min_sep"] = 20.0 if c == "nocas" else 400.0
        df["nmac"] = c == "nocas"
        _write(df.assign(**_cells("trajectories", c)),
               root / "trajectories" / f"cas={c}" / "trajectories.parquet")
    steps = np.arange(200, 4001, 200)
    log = pd.DataFrame(dict(step=steps, updates=steps // 2, episodes=3,
                            episode_return=-50 + 10 * np.log(steps) + rng.normal(0, 2, steps.size),
                            episode_length=200.0, nmac_per_episode=rng.uniform(0, 0.2, steps.size),
                            arrival_rate=rng.uniform(0.5, 1, steps.size),
                            alert_fraction=rng.uniform(0, 0.5, steps.size),
                            td_loss=np.r_[np.nan, 1 / steps[1:]], q_mean=-1.0,
                            epsilon=np.maximum(0.01, 1 - steps / 2000), steps_per_s=4000.0,
                            updates_per_s=100.0, wall_s=steps / 4000))
    (root / "artifacts").mkdir(parents=True, exist_ok=True)
    log.to_csv(root / "artifacts" / "0123456789abcdef.log.csv", index=False)
    if reward:
        write_reward_results(root)
    return root


FRONTIER_GRIDS = {"vicas_multi": {"mdp.reward.w_conflict": [25.0, 50.0]},
                  "corrected_closest": {"cas.w_c": [0.0, 0.05]},
                  "mvp": {"cas.lookahead_s": [10.0, 20.0], "cas.pz_margin": [1.2]}}


def write_frontier_results(root: Path, rates=(20, 40)) -> Path:
    """FIXTURE: a fake frontier run (`dac.frontier`): its frontier.json, the knob grids on
    seeds 0-1 (grid/) and on the held-out seed 100 (tune/), NMAC falling and route growing
    with each CAS's knob."""
    import json
    import shlex

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    settings = {"rates": list(rates), "seeds": [0, 1], "tune_seeds": [100],
                "grids": FRONTIER_GRIDS, "tuned": ["vicas_multi", "mvp"],
                "reference": {"cas": "corrected_closest", "setting": {"cas.w_c": 0.05}},
                "tuned_table_rate": 40, "tuned_table_cas": ["corrected_closest"],
                "defaults": {"vicas_multi": {"mdp.reward.w_conflict": 50.0},
                             "corrected_closest": {"cas.w_c": 0.05},
                             "mvp": {"cas.lookahead_s": 10.0, "cas.pz_margin": 1.2}}}
    (root / "frontier.json").write_text(json.dumps(settings))
    rng = np.random.default_rng(7)
    for sweep, seeds in (("grid", (0, 1)), ("tune", (100,))):
        for cas, grid in FRONTIER_GRIDS.items():
            keys = list(grid)
            points = [dict(zip(keys, vals, strict=True)) for vals in
                      __import__("itertools").product(*grid.values())]
            for i, point in enumerate(points):
                for rate in rates:
                    for seed in seeds:
                        row = dict(cas=cas, rate=rate, seed=seed, duration_s=300.0,
                                   nmac_paper=rate / (1 + i) + rng.normal(0, 0.1),
                                   route_len_norm=1.05 + 0.05 * i + 0.01 * rate / 10,
                                   nmac_events_per_fh=1.0, alert_frac=0.1, flight_hours=20.0,
                                   flights_created=200, flights_arrived=150, mean_airborne=50.0,
                                   wall_s=1.0)
                        knobs = [f"{k}={v!r}" for k, v in point.items()]
                        df = pd.DataFrame([row]).assign(**_cells("airspace", cas, rate=rate,
                                                                 seed=seed))
                        df["overrides"] = df["overrides"] + " " + " ".join(knobs)
                        name = shlex.quote(",".join([f"cas={cas}", *knobs, f"rate={rate}",
                                                     f"seed={seed}"]))
                        _write(df, root / sweep / name / "airspace.parquet")
    return root


EXPECTED = {  # notebook -> figures it must write from the fixture
    "01_airspace": ["performance_vs_rate", "pareto", "encounter_distribution",
                    "airborne_over_time"],
    "02_alerts": ["alert_frequency"],
    "03_stress": ["stress_nmac", "stress_closing_speed", "severity"],
    "04_policy_slices": ["policy_slices"],
    "05_trajectories": ["trajectories"],
    "06_training": ["training_curves"],
    "07_reward_weights": ["reward_tradeoff", "reward_grid_heatmaps", "reward_alert_frequency",
                          "reward_slices"],
    "08_frontiers": ["frontier"],
    "09_replay": [],    # needs a solved table and a network: skips on the fixture
    "10_surveillance": [],   # the fixture has no surveillance rows: skips
}
MAY_SKIP = {"09_replay", "10_surveillance"}
TABLES = {"01_airspace": ["performance", "encounter_distribution"], "03_stress": ["severity"],
          "07_reward_weights": ["reward_grid", "reward_dominance", "reward_trials"],
          "08_frontiers": ["frontier", "frontier_dominance", "frontier_tuned",
                           "frontier_comparison"]}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """Run `python -m dac.report` (in-process) on the fixture; returns (figures, summary)."""
    root = write_synthetic_results(tmp_path_factory.mktemp("results"))
    figures = tmp_path_factory.mktemp("figures")
    os.environ.setdefault("MPLBACKEND", "Agg")
    os.environ["DAC_ARTIFACTS"] = str(root / "artifacts")   # no table there: 09 skips
    # the frontier run beside, not inside, the results (its rows would join 01's variants)
    frontier = write_frontier_results(tmp_path_factory.mktemp("frontier_run") / "frontier")
    os.environ["DAC_FRONTIER"] = str(frontier)
    rc = report.main(["--results", str(root), "--figures", str(figures),
                      "--training-logs", str(root / "artifacts")])
    del os.environ["DAC_FRONTIER"]
    import json

    return rc, figures, {r["name"]: r for r in json.loads((figures / "report.json").read_text())}


def test_every_notebook_is_covered():
    names = {p.stem for p in report.notebook_paths()}
    assert names == set(EXPECTED), names


@pytest.mark.xdist_group("notebooks")  # one worker renders the module fixture
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_notebook_writes_its_figures(rendered, name):
    rc, figures, summary = rendered
    r = summary[name]
    assert r["ok"], r["error"]
    assert r["skipped"] == [] or name in MAY_SKIP, r["skipped"]
    for fig in EXPECTED[name]:
        for ext in ("png", "pdf"):
            p = figures / f"{fig}.{ext}"
            assert p.exists() and p.stat().st_size > 1000, p
    for tab in TABLES.get(name, []):
        for ext in ("csv", "md"):
            p = figures / f"{tab}.{ext}"
            assert p.exists() and p.stat().st_size > 0, p
    assert (figures / "notebooks" / f"{name}.ipynb").exists()


@pytest.mark.xdist_group("notebooks")  # one worker renders the module fixture
def test_report_exit_code(rendered):
    assert rendered[0] == 0


@pytest.mark.xdist_group("notebooks")  # one worker renders the module fixture
def test_performance_table_has_paper_beside_ours(rendered):
    _, figures, _ = rendered
    t = pd.read_csv(figures / "performance.csv")
    cell = t[(t["metric"] == "nmac_paper") & (t["cas"] == "vicas_multi") & (t["rate"] == 40)]
    assert len(cell) == 1
    assert cell["paper"].iloc[0] == 8.18 and np.isfinite(cell["ours"].iloc[0])
    assert cell["seeds"].iloc[0] == 2
    # D_TV is computed from enc_* against No CAS; No CAS against itself is 0
    d = t[(t["metric"] == "d_tv") & (t["cas"] == "nocas")]["ours"].dropna()
    assert len(d) and np.allclose(d, 0.0)
    assert "(4.83)" in (figures / "performance.md").read_text()


def test_missing_data_skips_without_failing(tmp_path):
    """Only part of the study run: no corrected CAS, no stress/slices/training at all.
    (In-process execution of the same notebook code, to keep the suite quick.)"""
    root = tmp_path / "results"
    write_synthetic_results(root, cas=("nocas", "vicas_multi"), rates=(5,), seeds=(0,),
                            reward=False)
    for sub in ("stress", "slices"):
        for p in (root / sub).rglob("*.parquet"):
            p.unlink()
    (root / "artifacts" / "0123456789abcdef.log.csv").unlink()
    figures = tmp_path / "figures"
    rc = report.main(["--results", str(root), "--figures", str(figures),
                      "--training-logs", str(root / "artifacts"),
                      "--only", "stress", "--only", "slices", "--only", "training",
                      "--only", "airspace", "--inprocess"])
    assert rc == 0
    import json

    summary = {r["name"]: r for r in json.loads((figures / "report.json").read_text())}
    for name in ("03_stress", "04_policy_slices", "06_training"):
        assert summary[name]["ok"] and summary[name]["skipped"], summary[name]
    assert summary["01_airspace"]["ok"] and (figures / "pareto.png").exists()


# ---------------------------------------------------------------- helpers of dac.report ----

def test_kind_of_by_sim_column_and_by_columns():
    assert analysis.kind_of(pd.DataFrame({"sim": ["stress"], "x": [1]})) == "stress"
    assert analysis.kind_of(pd.DataFrame(columns=["cas", "rate", "nmac_paper",
                                                "route_len_norm"])) == "airspace"
    assert analysis.kind_of(pd.DataFrame(columns=["cas", "aircraft", "t", "x", "y",
                                                "advisory"])) == "trajectories"
    assert analysis.kind_of(pd.DataFrame(columns=["cas", "x", "y", "advisory"])) == "slices"
    assert analysis.kind_of(pd.DataFrame(columns=["step", "episode_return"])) == "training"
    assert analysis.kind_of(pd.DataFrame(columns=["foo"])) is None


def test_d_tv_against_nocas_same_rate_and_seed():
    enc = dict(zip(analysis.ENCOUNTER_BINS, np.eye(6)[0], strict=True))
    enc2 = dict(zip(analysis.ENCOUNTER_BINS, [0.5, 0.5, 0, 0, 0, 0], strict=True))
    df = pd.DataFrame([dict(cas="nocas", rate=5, seed=0, **enc),
                       dict(cas="vicas_multi", rate=5, seed=0, **enc2),
                       dict(cas="vicas_multi", rate=10, seed=0, **enc2)])
    out = analysis.add_d_tv(analysis.add_labels(df, verbose=False))
    assert out["d_tv"].iloc[0] == 0.0
    assert out["d_tv"].iloc[1] == pytest.approx(0.5)
    assert np.isnan(out["d_tv"].iloc[2])  # no No CAS run at rate 10


def test_variants_and_repeats(tmp_path):
    base = dict(cas="corrected_closest", rate=5, seed=0, nmac_paper=1.0, route_len_norm=1.1)
    rows = [("a", "sim=airspace cas=corrected_closest rate=5 seed=0 cas.w_c=0.01", 1.0),
            ("b", "sim=airspace cas=corrected_closest rate=5 seed=0 cas.w_c=0.05", 2.0),
            ("c", "sim=airspace cas=corrected_closest rate=5 seed=0 cas.w_c=0.05", 3.0)]
    for i, (name, over, v) in enumerate(rows):
        p = tmp_path / name / "airspace.parquet"
        _write(pd.DataFrame([{**base, "nmac_paper": v, "overrides": over}]), p)
        os.utime(p, (1e9 + i, 1e9 + i))
    df = analysis.load_kind(tmp_path, "airspace", verbose=False)
    assert sorted(df["label"]) == ["CorrectedClosest [cas.w_c=0.01]",
                                   "CorrectedClosest [cas.w_c=0.05]"]
    # the repeated w_c=0.05 cell keeps the newest file's row
    assert df.set_index("variant").loc["cas.w_c=0.05", "nmac_paper"] == 3.0


@pytest.mark.parametrize("lo, hi", [(1.0, 1.9), (1.05, 2.4), (1.0, 10.0), (1.3, 9.0),
                                    (1.0, 10.5), (1.1, 5.0)])
def test_route_ticks_stay_in_range_and_spaced(lo, hi):
    """Log route-length ticks: inside [lo, hi], and on a log axis never closer than ~4 %
    of its span (1.1, 1.2, 1.3 overlap on a 10x axis; they are the ticks of a narrow one)."""
    from dac.analysis.plotting import route_ticks

    ticks = route_ticks(lo, hi)
    assert ticks and all(lo <= t <= hi for t in ticks)
    gaps = np.diff(np.log(ticks)) / np.log(hi / lo)
    assert gaps.min() > 0.04
    if hi <= 2.5 * lo:
        assert any(1.0 < t < 1.5 for t in ticks)
    if hi > 6 * lo:   # a wide axis: labels like "8.0" and "10.0" need more than 4 % apart
        assert min(b / a for a, b in zip(ticks, ticks[1:], strict=False)) >= 1.5


def test_reward_grid_keeps_the_simulator_modes_apart(tmp_path):
    """A grid flown in both modes: each mode's setting is its own mean (never pooled), and a
    CASIM setting is compared with the paper's weights in the CASIM mode."""
    write_reward_results(tmp_path, seeds=(0, 1), casim_offset=100.0)
    figures = tmp_path / "figures"
    os.environ.setdefault("MPLBACKEND", "Agg")
    assert report.main(["--results", str(tmp_path), "--figures", str(figures), "--only", "07",
                        "--inprocess"]) == 0
    grid = pd.read_csv(figures / "reward_grid.csv")
    multi = grid[(grid["cas"] == "vicas_multi") & (grid["setting"].str.startswith("250/25"))]
    by_mode = dict(zip(multi["mode"], multi["nmac_paper"], strict=True))
    # CASIM rows: 2 + 500/250 + 100 + seed, mean over seeds 0, 1
    assert by_mode["casim"] == pytest.approx(104.5)
    assert by_mode["default"] < 10
    dom = (figures / "reward_dominance.md").read_text()
    # 1000/100 [CASIM] (2 + 0.5 + 100 + 0.5 = 103.0) against the paper's weights in CASIM mode
    # (2 + 1 + 100 + 0.5 = 103.5, printed to 3 digits); pooled modes would compare with ~53
    assert "| grid [CASIM] | 2 | 300 | 1000/100 [CASIM] | 103 vs 104 (-0%" in dom
