"""A real scale-out run: a `cas=...` sweep through `hydra/launcher=ray` on a local Ray head.

Starts `ray start --head --block` on 127.0.0.1 (its own temp dir, a random auth token in the
environment: Ray >= 2.5x refuses to start without one), runs a small sweep of every table CAS
and No CAS through the hydra-ray-launcher connected to that head, checks every parquet, then
stops the head (terminating the `--block` process stops the processes it started).
Needs the `cluster` extra: `pip install -e '.[cluster]'`.
"""

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from dac.analysis import results

ROOT = Path(__file__).resolve().parent.parent
CAS = ["nocas", "vicas_closest", "vicas_multi", "vicas_sum"]

pytestmark = pytest.mark.slow


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_head(tmp_path):
    pytest.importorskip("ray", reason="ray is not installed (pip install -e '.[cluster]')")
    pytest.importorskip("hydra_plugins.hydra_ray_launcher",
                        reason="hydra-ray-launcher is not installed (pip install -e '.[cluster]')")
    ray_bin = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    if ray_bin is None:
        pytest.skip("the `ray` command is not on PATH")
    port = free_port()
    env = dict(os.environ, RAY_AUTH_TOKEN=secrets.token_hex(32), RAY_USAGE_STATS_ENABLED="0")
    # a short temp dir: Ray's unix socket paths must stay under ~100 characters
    tmp = Path("/tmp") / f"ray-dac-{secrets.token_hex(4)}"
    head = subprocess.Popen(
        [ray_bin, "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}",
         "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
         "--object-store-memory=100000000", f"--temp-dir={tmp}"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    address = f"127.0.0.1:{port}"
    deadline = time.time() + 120
    while time.time() < deadline:
        if head.poll() is not None:
            pytest.fail(f"ray head exited: {head.stdout.read()}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(1)
    else:
        head.kill()
        pytest.fail("ray head did not open its port within 120 s")
    yield address, env
    head.send_signal(signal.SIGTERM)
    try:
        head.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(head.pid, signal.SIGKILL)
        head.wait()
    shutil.rmtree(tmp, ignore_errors=True)


def test_cas_sweep_through_the_ray_launcher(ray_head, tmp_path):
    address, env = ray_head
    outputs = tmp_path / "outputs"
    env = dict(env, DAC_OUTPUTS=str(outputs), RAY_ADDRESS=address)
    args = [sys.executable, "-m", "dac.run", "-m", f"cas={','.join(CAS)}", "mdp=small",
            "rate=20", "sim.duration_s=100", "sim.n_initial=30", "sweep_id=ray",
            "hydra/launcher=ray", f"hydra.launcher.ray.init.address={address}",
            "+hydra.launcher.ray.remote.num_cpus=1",
            # the launcher sets a default object store size, which ray.init refuses when
            # joining an existing cluster: null keeps it out
            "+hydra.launcher.ray.init.object_store_memory=null",
            # the jobs run in Ray's workers, whose environment is the head's: DAC_OUTPUTS
            # reaches them through the job's runtime_env (or set it before `ray start`)
            f'+hydra.launcher.ray.init.runtime_env={{env_vars:{{DAC_OUTPUTS:"{outputs}"}}}}']
    out = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Ray Launcher is launching 4 jobs" in out.stdout + out.stderr
    files = sorted((outputs / "multirun" / "ray").rglob("airspace.parquet"))
    assert len(files) == len(CAS), out.stdout[-3000:] + out.stderr[-3000:]
    rows = pd.concat([pd.read_parquet(f) for f in files])
    assert sorted(rows["cas"]) == sorted(CAS)
    for col in results.AIRSPACE_COLUMNS:
        assert col in rows and rows[col].notna().all(), col
    assert (rows["flights_created"] > 30).all()
    # one table, built once for the whole sweep (the three table CAS share it)
    assert len(list((outputs / "artifacts").rglob("*.npz"))) == 1
