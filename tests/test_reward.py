"""Reward weights as a research knob: the `reward_grid` preset, the Optuna search
(`reward_search`), and the helpers of `dac.analysis.search`.

The end-to-end checks run the real commands on the coarse table (`mdp=small`) with short
airspace runs; what they compare against is independent of the code under test: the default
config's weights, the job parquet files' own rows, a brute-force Pareto front.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from dac.analysis import results, search
from dac.core.artifacts import config_hash, get_or_build
from dac.core.config import CONF_DIR, ConfigError, compose

ROOT = Path(__file__).resolve().parent.parent
SHORT = ["mdp=small", "sim.duration_s=60", "sim.n_initial=15"]


def run_cli(args, outputs, timeout=None):
    """`dac.run args` in process (`conftest.run_command`; the launcher's workers are real)."""
    from conftest import run_command

    return run_command("dac.run", args, outputs)


def hydra_compose(overrides):
    """The composed config with its `hydra` node (the sweeper settings)."""
    from hydra import compose as hc
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hc(config_name="config", overrides=overrides, return_hydra_config=True)


# ---------------------------------------------------------------- the grid preset --------

def test_grid_preset_spans_the_papers_weights():
    paper = compose([]).mdp.reward  # the default (the paper's) weights
    cfg = hydra_compose(["experiment=reward_grid"])
    params = {k: [v.strip() for v in str(v).split(",")]
              for k, v in cfg.hydra.sweeper.params.items()}
    for key in ("w_rho", "w_conflict"):
        values = sorted(float(v) for v in params[f"mdp.reward.{key}"])
        assert len(values) == 3 and values[1] == float(paper[key]), (key, values)
        assert values[0] < values[1] < values[2]
    assert set(params["cas"]) == {"vicas_multi", "vicas_closest"}
    assert sorted(float(r) for r in params["rate"]) == [10.0, 40.0]
    assert sorted(int(s) for s in params["seed"]) == [0, 1, 2]
    assert cfg.sweep_id == "reward_grid"
    # the grid's paper point is keyed like the default config: it shares the paper's table
    from dac.core.config import subtree
    from dac.table.vi import table_key

    centre = [f"mdp.reward.{k}={sorted(params[f'mdp.reward.{k}'], key=float)[1]}"
              for k in ("w_rho", "w_conflict")]
    assert config_hash(table_key(subtree(compose(centre), "mdp"))) == \
        config_hash(table_key(subtree(compose([]), "mdp")))
    # the weights are the outermost axes: the jobs sharing a table run one after another
    assert list(params)[:2] == ["mdp.reward.w_rho", "mdp.reward.w_conflict"]


def test_grid_runs_on_the_small_table_shares_tables_and_resumes(tmp_path):
    args = ["-m", "experiment=reward_grid", *SHORT, "mdp.reward.w_conflict=50", "rate=40",
            "seed=0"]
    out = run_cli(args, tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    files = sorted((tmp_path / "multirun" / "reward_grid").rglob("airspace.parquet"))
    assert len(files) == 6  # 3 w_rho x 2 CAS
    rows = []
    for p in files:
        cfg = results.read_config(p)
        df = pd.read_parquet(p)
        assert len(df) == 1 and df["cas"].iloc[0] == cfg.cas.name
        assert f"mdp.reward.w_rho={cfg.mdp.reward.w_rho:g}" in p.parent.name
        rows.append(dict(w_rho=cfg.mdp.reward.w_rho, cas=cfg.cas.name,
                         alert_frac=df["alert_frac"].iloc[0]))
    rows = pd.DataFrame(rows)
    assert sorted(set(rows["w_rho"])) == [250.0, 500.0, 1000.0]
    # one table per weight setting, shared by the two CAS; the weights reach the policy
    keys = sorted((tmp_path / "artifacts" / "qtable").glob("*.npz.json"))
    assert len(keys) == 3
    assert len(list((tmp_path / "artifacts" / "qtable").glob("*.npz"))) == 3
    for cas, g in rows.groupby("cas"):
        assert g["alert_frac"].nunique() == 3, (cas, g)
    # resume: the same command skips every finished cell and rewrites nothing
    mtimes = [p.stat().st_mtime_ns for p in files]
    again = run_cli(args, tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    assert again.stdout.count("complete, skipped") == 6, again.stdout
    assert [p.stat().st_mtime_ns for p in files] == mtimes


def _build_once_worker(path: str, log: str) -> bool:
    """A joblib job asking for the artifact at `path`; the build logs itself and is slow."""

    def build(tmp):
        with open(log, "a") as fh:
            fh.write(f"{os.getpid()}\n")
        time.sleep(1.0)
        Path(tmp).write_text("table")

    _, cached = get_or_build(path, build, lambda p: Path(p).read_text() == "table")
    return cached


def test_parallel_joblib_jobs_build_a_shared_table_once(tmp_path):
    """The joblib launcher's workers (loky processes) wanting the same table at the same
    time: one builds it, the others wait on the lock and read it."""
    joblib = pytest.importorskip("joblib")
    path, log = tmp_path / "qtable" / "t.npz", tmp_path / "builds.log"
    cached = joblib.Parallel(n_jobs=2, backend="loky")(
        joblib.delayed(_build_once_worker)(str(path), str(log)) for _ in range(4))
    assert len(log.read_text().splitlines()) == 1
    assert sorted(cached) == [False, True, True, True]


# ---------------------------------------------------------------- dac.analysis.search -------------

def test_run_seeds_runs_each_seed_and_objectives_are_their_means():
    cfg = compose(["experiment=reward_search", "search.seeds=[3,1,4]"])
    seen = []

    def run(c):
        seen.append(int(c.seed))
        return pd.DataFrame({"cas": ["x"], "seed": [int(c.seed)], "nmac_paper": [c.seed * 2.0],
                             "route_len_norm": [1.0 + c.seed / 10]})

    df = search.run_seeds(cfg, run)
    assert seen == [3, 1, 4] and list(df["seed"]) == [3, 1, 4]
    assert search.objectives(cfg, df) == pytest.approx((16 / 3, 1 + 0.8 / 3))
    plain = compose([])  # no `search` block: one run of the config's seed, nothing returned
    assert list(search.run_seeds(plain, run)["seed"]) == [int(plain.seed)]
    assert search.objectives(plain, df) is None


@pytest.mark.parametrize("override, message", [
    ("search.objectives=[nmac,route_len_norm]", "search.objectives.*'nmac'.*valid:.*nmac_paper"),
    ("search.seeds=[]", "search.seeds"),
])
def test_bad_search_settings_name_the_key(override, message):
    cfg = compose(["experiment=reward_search", override])
    with pytest.raises(ConfigError, match=message):
        search.run_seeds(cfg, lambda c: pytest.fail("ran despite a bad config"))


def test_pareto_mask_matches_brute_force():
    rng = np.random.default_rng(1)
    v = rng.integers(0, 6, size=(40, 2)).astype(float)  # ties and duplicates included
    v[3] = np.nan
    brute = []
    for i, a in enumerate(v):
        dominated = any(np.all(b <= a) and np.any(b < a) for j, b in enumerate(v)
                        if j != i and np.isfinite(b).all())
        brute.append(bool(np.isfinite(a).all() and not dominated))
    assert list(search.pareto_mask(v)) == brute


# ---------------------------------------------------------------- the Optuna search ------

def test_two_trial_search_writes_its_table_and_a_rerun_continues(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    args = ["-m", "hydra/sweeper=optuna", "experiment=reward_search", *SHORT,
            "search.seeds=[0,1]", "hydra.sweeper.n_trials=2"]
    out = run_cli(args, tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    sweep = tmp_path / "multirun" / "reward_search" / "vicas_multi_rate40"
    assert (sweep / "optuna.db").exists()
    trials = pd.read_parquet(sweep / "trials.parquet")
    assert list(trials["trial"]) == [0, 1] and set(trials["state"]) == {"COMPLETE"}
    paper = compose([]).mdp.reward
    first = trials.iloc[0]  # trial 0: the config's own (the paper's) weights
    assert (first["w_rho"], first["w_conflict"]) == (paper.w_rho, paper.w_conflict)
    assert (first["w_a"], first["w_nmac"]) == (paper.w_a, paper.w_nmac)
    assert trials.iloc[1]["w_rho"] != paper.w_rho
    # each trial's objectives (what the job returned) are its parquet's means over the seeds
    jobs = {}
    for p in sweep.rglob("airspace.parquet"):
        r = results.read_config(p).mdp.reward
        jobs[(r.w_rho, r.w_conflict)] = pd.read_parquet(p)
    assert len(jobs) == 2
    for t in trials.itertuples():
        df = jobs[(t.w_rho, t.w_conflict)]
        assert sorted(df["seed"]) == [0, 1]
        assert df["nmac_paper"].nunique() == 2 or df["route_len_norm"].nunique() == 2
        assert t.nmac_paper_mean == pytest.approx(df["nmac_paper"].mean(), rel=1e-12)
        assert t.route_len_norm_mean == pytest.approx(df["route_len_norm"].mean(), rel=1e-12)
    values = trials[["nmac_paper_mean", "route_len_norm_mean"]].to_numpy()
    assert list(trials["pareto"]) == list(search.pareto_mask(values))
    assert results.read_config(sweep / "trials.parquet").search.seeds == [0, 1]

    # the same command again continues the study from its storage, with new weights
    again = run_cli([*args[:-1], "hydra.sweeper.n_trials=1"], tmp_path)
    assert again.returncode == 0, again.stderr[-3000:]
    more = pd.read_parquet(sweep / "trials.parquet")
    assert list(more["trial"]) == [0, 1, 2]
    pd.testing.assert_frame_equal(more.iloc[:2][["w_rho", "nmac_paper_mean"]],
                                  trials[["w_rho", "nmac_paper_mean"]])
    new = more.iloc[2]
    assert (new["w_rho"], new["w_conflict"]) not in set(zip(trials["w_rho"],
                                                            trials["w_conflict"], strict=True))


def test_search_preset_is_multi_objective_over_the_weights():
    cfg = hydra_compose(["experiment=reward_search"])
    sw = cfg.hydra.sweeper
    assert list(sw.direction) == ["minimize"] * len(cfg.search.objectives)
    assert list(cfg.search.objectives) == ["nmac_paper", "route_len_norm"]
    assert {"mdp.reward.w_rho", "mdp.reward.w_conflict"} <= set(sw.params)
    assert OmegaConf.select(cfg, "hydra.sweeper.storage").startswith("sqlite:///")
    assert str(cfg.hydra.sweep.dir) in sw.storage  # the storage lives in the sweep folder
