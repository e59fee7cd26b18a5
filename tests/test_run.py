"""`python -m dac.run`: one parquet per job, deterministic rows, clear errors on bad input."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dac.analysis import results
from dac.analysis import summary as analysis
from dac.cli.entry import expand_all
from dac.core.config import ConfigError, compose, group_options
from dac.sim import run_experiment

ROOT = Path(__file__).resolve().parent.parent


def run_cli(args, outputs):
    env = dict(os.environ, DAC_OUTPUTS=str(outputs))
    return subprocess.run([sys.executable, "-m", "dac.run", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def parquets(root):
    return sorted(Path(root).rglob("*.parquet"))


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    return tmp_path_factory.mktemp("artifacts")


def test_same_config_and_seed_give_identical_rows(artifacts):
    over = ["cas=vicas_multi", "mdp=small", f"paths.artifacts={artifacts}", "rate=60",
            "sim.duration_s=150", "sim.n_initial=60", "seed=3"]
    a = run_experiment(compose(over)).drop(columns="wall_s")
    b = run_experiment(compose(over)).drop(columns="wall_s")
    pd.testing.assert_frame_equal(a, b)
    c = run_experiment(compose(over[:-1] + ["seed=4"])).drop(columns="wall_s")
    assert not a.equals(c)
    assert a["alert_frac"].iloc[0] > 0 and a["flights_created"].iloc[0] > 60


def test_cli_writes_one_parquet_with_columns_and_config(tmp_path, artifacts, in_process):
    args = ["sim=airspace", "cas=vicas_closest", "mdp=small", f"paths.artifacts={artifacts}",
            "rate=20", "seed=1", "sim.duration_s=100", "sim.n_initial=30"]
    out1 = run_cli(args, tmp_path / "a")
    assert out1.returncode == 0, out1.stderr
    out2 = in_process("dac.run", args, tmp_path / "b")    # the same command, in process
    assert out2.returncode == 0, out2.stderr
    (p1,), (p2,) = parquets(tmp_path / "a"), parquets(tmp_path / "b")
    line = out1.stdout.strip().splitlines()[-1]
    assert line.startswith("airspace cas=vicas_closest seed=1 rate=20:") and str(p1) in line
    df1, df2 = pd.read_parquet(p1), pd.read_parquet(p2)
    assert len(df1) == 1
    for col in results.AIRSPACE_COLUMNS:
        assert col in df1, col
    assert df1["choice_cas"].iloc[0] == "vicas_closest"
    assert df1["choice_mdp"].iloc[0] == "small"
    assert df1["choice_sim"].iloc[0] == "airspace"
    assert "rate=20" in df1["overrides"].iloc[0]
    pd.testing.assert_frame_equal(df1.drop(columns="wall_s"), df2.drop(columns="wall_s"))
    cfg = results.read_config(p1)
    assert cfg.cas.name == "vicas_closest" and cfg.rate == 20
    assert not list(Path(p1).parent.glob(".*.tmp"))


@pytest.mark.parametrize("args, message", [
    (["rate=0", "cas=nocas"], "rate"),
    (["rate=-5", "cas=nocas"], "rate"),
    (["cas=no_such_cas"], "valid cas options: .*nocas.*vicas_closest.*vicas_multi"),
    (["sim=stress", "cas=nocas", "sim.n_aircraft=1"], "sim.n_aircraft"),
    (["cas=vicas_multi", "cas.q_dtype=float16"],
     r"cas\.q_dtype='float16': must be one of float64, float32"),
])
def test_bad_input_fails_clearly_and_writes_nothing(tmp_path, args, message, in_process):
    out = in_process("dac.run", args, tmp_path)
    assert out.returncode != 0

    assert re.search(message, out.stderr), out.stderr
    assert "Traceback" not in out.stderr
    assert parquets(tmp_path) == []


def test_bad_input_through_run_experiment():
    with pytest.raises(ConfigError, match="rate"):
        run_experiment(compose(["cas=nocas", "rate=0"]))
    cfg = compose(["cas=nocas"])
    cfg.cas._target_ = "dac.cas.bogus"     # a CAS is what its factory builds
    with pytest.raises(ConfigError, match="valid cas options: .*nocas"):
        run_experiment(cfg)


def test_cas_all_expands_to_every_option_and_turns_on_multirun():
    argv = expand_all(["cas=all", "rate=5,10"])
    assert argv[0] == "--multirun"
    # every option but those marked cas.in_all: false (the variants beyond the paper)
    beyond = {"corrected_attention", "corrected_closest_airspace", "corrected_attention_airspace"}
    assert beyond <= set(group_options("cas"))
    assert argv[1] == "cas=" + ",".join(c for c in group_options("cas") if c not in beyond)
    assert expand_all(["-m", "cas=all"])[0] == "-m" and len(expand_all(["-m", "cas=all"])) == 2
    assert expand_all(["cas=nocas"]) == ["cas=nocas"]


def test_d_tv_table_pairs_rows_with_nocas():
    bins = ["enc_1", "enc_2", "enc_3", "enc_4", "enc_5", "enc_6plus"]
    ref = np.array([0.5, 0.2, 0.1, 0.1, 0.05, 0.05])
    alt = np.array([0.4, 0.2, 0.1, 0.1, 0.1, 0.1])
    rows = []
    for seed in (0, 1):
        for cas, dist in (("nocas", ref), ("vicas_multi", alt)):
            rows.append(dict(cas=cas, rate=5.0, seed=seed, **dict(zip(bins, dist, strict=True))))
    df = analysis.add_d_tv(pd.DataFrame(rows))
    np.testing.assert_allclose(df.loc[df.cas == "nocas", "d_tv"], 0.0)
    np.testing.assert_allclose(df.loc[df.cas == "vicas_multi", "d_tv"], 0.1)
