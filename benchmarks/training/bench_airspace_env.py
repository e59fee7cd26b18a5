"""Throughput of training the correction in the airspace (correction.env=airspace).

    PYTHONPATH=. python benchmarks/training/bench_airspace_env.py [--mdp mid3] [--seconds 20]
                 [--correction closest|sector|attention]

Prints, per take-off rate (the episode's rate fixed at each in turn):
1. transitions/s of `AirspaceBatch.step` with random actions (aircraft-steps per second of
   environment alone, the warm-up excluded), with the mean airborne count;
2. end-to-end training transitions/s (acting, stepping, learning at the configured batch and
   train_freq) over a short run with learning from the start, and the wall time the
   configured `total_steps` would take at that rate, and the process's peak memory.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
import torch

from dac.core.config import compose
from dac.correction.airspace_env import AirspaceBatch
from dac.correction.dqn import train
from dac.table.mdp import N_ACTIONS
from dac.table.vi import table_from_config


def bench_env(cfg, table, seconds: float) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    env = AirspaceBatch(cfg, table, rng)
    env.reset()
    steps, rows, t0 = 0, [], time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n = env.obs.shape[0]
        _, _, _, info = env.step(rng.integers(0, N_ACTIONS, n))
        if info["window_end"]:
            t_pause = time.perf_counter()
            env.reset(info["_episode"])
            t0 += time.perf_counter() - t_pause      # the warm-up is not timed
        steps += n
        rows.append(n)
    return steps / (time.perf_counter() - t0), float(np.mean(rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mdp", default="mid3")
    ap.add_argument("--correction", default="closest")
    ap.add_argument("--rates", default="20,40,60")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--train-steps", type=int, default=40000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    base = [f"mdp={args.mdp}", f"correction={args.correction}", "correction/env=airspace"]
    cfg = compose(base)
    table = table_from_config(cfg, progress=False)
    total = int(cfg.correction.dqn.total_steps)
    print(f"mdp={args.mdp} correction={args.correction} env=airspace "
          f"(warm-up {cfg.correction.env.warmup_s:g} s, window {cfg.correction.env.window_s:g} s)"
          f" batch={cfg.correction.dqn.batch_size} train_freq={cfg.correction.dqn.train_freq}"
          f" torch={torch.__version__}")
    for rate in (float(r) for r in args.rates.split(",")):
        at = [*base, f"correction.env.rate.min={rate}", f"correction.env.rate.max={rate}"]
        env_rate, airborne = bench_env(compose(at), table, args.seconds)
        short = compose([*at, f"correction.dqn.total_steps={args.train_steps}",
                         "correction.dqn.learning_starts=2000",
                         "correction.dqn.checkpoint_every=0"])
        t0 = time.perf_counter()
        res = train(short, table, progress=False)
        wall = time.perf_counter() - t0
        per_s = res.steps / wall
        print(f"rate {rate:4g}: env {env_rate:8.0f} transitions/s ({airborne:5.0f} airborne); "
              f"training {per_s:7.0f} transitions/s, {res.updates / wall:5.0f} updates/s -> "
              f"total_steps={total:,} in {total / per_s / 60:5.1f} min")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory {peak:.0f} MiB")


if __name__ == "__main__":
    main()
