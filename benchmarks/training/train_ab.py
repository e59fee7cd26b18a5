"""A/B of end-to-end training cost: two checkouts of dac, interleaved in fresh processes.

    git archive <old commit> | tar -x -C /tmp/dac_old
    python benchmarks/training/train_ab.py --old /tmp/dac_old --new . --outputs outputs/ab \
        [--repeat 2]

Each run trains the default `correction=closest` config for `--steps` environment steps with
learning from step 2000 (so updates run throughout, as in ~95% of a default training) and
prints its wall and CPU (process) time and the load average at its start: on a shared machine
the CPU time is the steadier figure. `--extra` adds overrides to the new checkout's runs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

SNIP = r'''
import json, sys, time
from dac.core.config import compose
from dac.table.vi import table_from_config
from dac.correction.dqn import train
out, steps, extra = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
cfg = compose(["correction=closest", f"paths.outputs={out}",
               f"correction.dqn.total_steps={steps}", "correction.dqn.learning_starts=2000",
               f"correction.dqn.log_every={steps}", "correction.dqn.checkpoint_every=0", *extra])
table = table_from_config(cfg, progress=False)
c0, w0 = time.process_time(), time.perf_counter()
res = train(cfg, table, progress=False)
print(json.dumps({"steps": res.steps, "updates": res.updates,
                  "wall_s": round(time.perf_counter() - w0, 1),
                  "cpu_s": round(time.process_time() - c0, 1)}))
'''


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--old", required=True, help="root of the old checkout")
    ap.add_argument("--new", default=".", help="root of the new checkout")
    ap.add_argument("--outputs", default="outputs/ab", help="artifact cache (table) for both")
    ap.add_argument("--steps", type=int, default=30000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--extra", nargs="*", default=[])
    args = ap.parse_args()
    outputs = str(Path(args.outputs).resolve())
    runs = [("old", args.old, []), ("new", args.new, args.extra)] * args.repeat
    for name, root, extra in runs:
        root = str(Path(root).resolve())
        load = open("/proc/loadavg").read().split()[:3]
        env = {**os.environ, "PYTHONPATH": root}
        r = subprocess.run([sys.executable, "-c", SNIP, outputs, str(args.steps), *extra],
                           cwd=root, env=env, capture_output=True, text=True)
        line = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr[-400:]
        print(f"{name}: load {' '.join(load)}: {json.loads(line) if r.returncode == 0 else line}",
              flush=True)


if __name__ == "__main__":
    main()
