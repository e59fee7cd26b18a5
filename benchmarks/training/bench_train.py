"""Time the hot paths of deep-correction training and print the figures.

    python benchmarks/training/bench_train.py                     # default mdp (mid3) table
    python benchmarks/training/bench_train.py --mdp small --quick
    python benchmarks/training/bench_train.py --mdp small --correction attention   # issue 37
    python benchmarks/training/bench_train.py --mdp small --correction attention --envs '' \
        --batches 1024 --threads 1 --train '' correction.max_intruders=16 \
        correction.dqn.embed=32 correction.dqn.heads=4     # updates/s of one network size

1. environment steps/s of `TrafficBatch` (random ownship actions), per number of batched envs;
2. gradient updates/s of `gradient_step` per batch size and torch thread count;
3. end-to-end training steps/s (acting + stepping + learning at the configured train_freq)
   over a short run with learning from the start, per (n_envs, batch_size, train_freq).
From (3) it prints the wall time the configured `total_steps` would take (the first setting
is the default: 32 environments, batch 256 every 8 steps).

Run it with the worktree on the path (`PYTHONPATH=. python benchmarks/training/bench_train.py`) so
that it times this checkout's `dac`. To compare learning curves of two trainings, see
benchmarks/training/training_curves.py.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from dac.cas.encoding import Encoder
from dac.core.config import compose
from dac.correction.dqn import gradient_step, make_networks, train
from dac.correction.env import EnvParams, TrafficBatch
from dac.correction.replay import ReplayBuffer
from dac.table.mdp import N_ACTIONS
from dac.table.vi import table_from_config


def bench_env(cfg, table, n_envs: int, seconds: float) -> float:
    params = EnvParams.from_config(cfg)
    rng = np.random.default_rng(0)
    env = TrafficBatch(params, table, n_envs, rng)
    env.reset()
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        reward, term, trunc, _ = env.step(rng.integers(0, N_ACTIONS, n_envs))
        done = term | trunc
        if done.any():
            env.reset(done)
        steps += n_envs
    return steps / (time.perf_counter() - t0)


def bench_updates(cfg, batch_size: int, threads: int, seconds: float) -> float:
    torch.set_num_threads(threads)
    dqn = cfg.correction.dqn
    enc = Encoder.from_config(cfg.correction)      # the input size of the correction's encoding
    q_net, target, opt = make_networks(dqn, "cpu", enc)
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(20000, rng, obs_dim=enc.obs_dim)
    m, d = 20000, enc.obs_dim
    buf.add(rng.random((m, d), dtype=np.float32), -rng.random((m, N_ACTIONS)),
            rng.integers(0, N_ACTIONS, m), rng.random(m), rng.random((m, d), dtype=np.float32),
            -rng.random((m, N_ACTIONS)), rng.random(m) < 0.01)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        gradient_step(buf.sample(batch_size), q_net, target, opt, 0.25, float(dqn.discount),
                      bool(dqn.double_q), float(dqn.huber_delta), float(dqn.grad_clip))
        n += 1
    return n / (time.perf_counter() - t0)


def bench_train(overrides, steps: int, threads: int) -> tuple[float, float]:
    cfg = compose(overrides + [f"correction.dqn.total_steps={steps}",
                               "correction.dqn.learning_starts=2000",
                               f"correction.dqn.threads={threads}",
                               f"correction.dqn.log_every={steps}"])
    table = table_from_config(cfg, progress=False)
    res = train(cfg, table, progress=False)
    return res.steps / res.wall_s, res.updates / res.wall_s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mdp", default=None, help="mdp option (default: the config's)")
    ap.add_argument("--correction", default="closest")
    ap.add_argument("--envs", default="1,8,16,32")
    ap.add_argument("--batches", default="64,256")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--train", default="32:256:8,16:256:8,16:64:2",
                    help="n_envs:batch_size:train_freq settings of the end-to-end run")
    ap.add_argument("--train-steps", type=int, default=20000)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("overrides", nargs="*", help="config overrides (e.g. correction.dqn.embed=32)")
    args = ap.parse_args()
    if args.quick:
        args.seconds, args.train_steps = 1.0, 6000
    base = ([f"correction={args.correction}"] + ([f"mdp={args.mdp}"] if args.mdp else [])
            + list(args.overrides))
    cfg = compose(base)
    table = table_from_config(cfg, progress=False)
    torch.set_num_threads(1)
    print(f"mdp={cfg.mdp.name} correction={cfg.correction.name} "
          f"n_intruders={dict(cfg.correction.env.n_intruders)} torch={torch.__version__}")
    if args.overrides:
        print("overrides:", " ".join(args.overrides))
    print("\n1. environment steps/s (random actions)")
    for n in map(int, filter(None, args.envs.split(","))):
        print(f"   n_envs={n:3d}: {bench_env(cfg, table, n, args.seconds):9.0f} steps/s")
    print("\n2. gradient updates/s")
    for t in map(int, args.threads.split(",")):
        for b in map(int, args.batches.split(",")):
            print(f"   threads={t} batch={b:4d}: {bench_updates(cfg, b, t, args.seconds):7.0f} "
                  f"updates/s")
    print(f"\n3. end-to-end training ({args.train_steps} steps, learning from step 2000, "
          f"threads=1)")
    total = int(cfg.correction.dqn.total_steps)
    for spec in filter(None, args.train.split(",")):
        e, b, f = spec.split(":")
        over = base + [f"correction.env.n_envs={e}", f"correction.dqn.batch_size={b}",
                       f"correction.dqn.train_freq={f}"]
        sps, ups = bench_train(over, args.train_steps, 1)
        print(f"   n_envs={e} batch={b} train_freq={f}: {sps:7.0f} steps/s, {ups:6.0f} "
              f"updates/s -> total_steps={total} in {total / sps / 60:5.1f} min")


if __name__ == "__main__":
    main()
