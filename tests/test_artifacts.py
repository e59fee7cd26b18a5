"""The artifact cache: hit, miss on a changed config, damaged file rebuilt, one build at a time."""

import json
import subprocess
import sys
import threading

import pytest

from dac.core.artifacts import artifact_path, config_hash, get_or_build
from dac.core.config import ConfigError, compose
from dac.table.vi import load_table, table_key


def test_hash_is_order_independent_and_sensitive():
    assert config_hash({"a": 1, "b": [1, 2]}) == config_hash({"b": [1, 2], "a": 1})
    assert config_hash({"a": 1}) != config_hash({"a": 2})


def test_cache_hit_miss_and_damage(tmp_path):
    base = ["mdp=small", f"paths.outputs={tmp_path}"]
    first = load_table(base, progress=False)
    assert first.meta["cached"] is False
    second = load_table(base, progress=False)
    assert second.meta["cached"] is True and second.meta["path"] == first.meta["path"]
    assert (second.q == first.q).all()
    changed = load_table(base + ["mdp.reward.w_nmac=5000"], progress=False)
    assert changed.meta["cached"] is False and changed.meta["path"] != first.meta["path"]
    # the name of a grid does not change its table, the discount does
    cfg = compose(base)
    k1 = table_key(dict(cfg.mdp))
    cfg2 = compose(base + ["mdp.name=renamed"])
    assert config_hash(table_key(dict(cfg2.mdp))) == config_hash(k1)
    with open(first.meta["path"], "wb") as fh:
        fh.write(b"not a table")
    rebuilt = load_table(base, progress=False)
    assert rebuilt.meta["cached"] is False
    assert (rebuilt.q == first.q).all()


def test_concurrent_callers_build_once(tmp_path):
    path = artifact_path(tmp_path, "thing", {"x": 1}, "txt")
    builds = []

    def build(tmp):
        builds.append(1)
        tmp.write_text("done")

    def worker():
        get_or_build(path, build, lambda p: p.read_text() == "done")

    threads = [threading.Thread(target=worker) for _ in range(4)]
    [t.start() for t in threads]
    [t.join() for t in threads]
    assert len(builds) == 1 and path.read_text() == "done"


def test_failed_build_leaves_no_file(tmp_path):
    path = artifact_path(tmp_path, "thing", {"x": 2}, "txt")

    def build(tmp):
        tmp.write_text("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        get_or_build(path, build, lambda p: True)
    assert not path.exists()
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


def test_solve_command_reports_json_and_caches(tmp_path):
    cmd = [sys.executable, "-m", "dac.solve", "mdp=small", f"paths.outputs={tmp_path}",
           f"hydra.run.dir={tmp_path}/run", "hydra.output_subdir=null"]
    out1 = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    out2 = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    r1, r2 = json.loads(out1.strip().splitlines()[-1]), json.loads(out2.strip().splitlines()[-1])
    for key in ("states", "nnz", "sweeps", "residual", "build_s", "solve_s", "cached", "path"):
        assert key in r1
    assert r1["cached"] is False and r2["cached"] is True
    assert r1["states"] == 17 * 13 * 13


def test_bad_inputs_name_the_key():
    with pytest.raises(ConfigError, match="mid3.*small|valid mdp options"):
        compose(["mdp=nope"])
    from dac.table.vi import solve

    for override, key in [("mdp.grid.rho.n=0", "mdp.grid.rho.n"),
                          ("mdp.solver.discount=1.5", "mdp.solver.discount"),
                          ("mdp.solver.discount=0", "mdp.solver.discount"),
                          ("mdp.reward.w_nmac=-1", "mdp.reward.w_nmac")]:
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            solve(compose(["mdp=small", override]).mdp, progress=False)


def test_solve_command_bad_option_is_clear(tmp_path):
    cmd = [sys.executable, "-m", "dac.solve", "mdp=nope", f"paths.outputs={tmp_path}"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode != 0
    assert "valid mdp options" in res.stderr and "mid3" in res.stderr
    assert "Traceback" not in res.stderr
