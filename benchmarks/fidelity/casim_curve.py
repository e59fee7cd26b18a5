"""NMAC rate and route length of an airspace run over time, beside the paper's two numbers.

    python -m benchmarks.fidelity.casim_curve --out outputs/casim/rate60_curve.csv --seeds 0 1 2
    python -m benchmarks.fidelity.casim_curve --plot outputs/casim/rate60_curve.csv \
        --figure docs/figures/casim_rate60_curve.png

Steps one `dac.sim.airspace.Airspace` per seed (default: VICASMulti at rate 60 in the CASIM
mode, 5000 s) and records the run's cumulative metrics (`Airspace.summary()`: the paper's
NMAC rate and the normalized route length of the flights arrived so far) every `--every`
seconds, so one run gives every horizon t <= duration. Trailing arguments after `--` are
Hydra overrides. `--plot` draws mean +/- s.e. over seeds against the paper's value and s.e.
(`dac.core.paper`) for the same CAS and rate.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from dac.core import paper
from dac.core.artifacts import atomic_write
from dac.sim import metrics

CASIM = ["sim.casim.shared_sensor=true", "sim.casim.unwrapped_heading_error=true",
         "sim.casim.dest_scale=route"]
METRICS = (("nmac_paper", "NMAC / flight hour (x 1e-3)"),
           ("route_len_norm", "normalized route length"))


def curve(cas_name: str, rate: float, seed: int, every_s: float, overrides: list[str]
          ) -> pd.DataFrame:
    """Rows (t, metrics so far) of one run, every `every_s` seconds of simulated time."""
    from dac.cas.base import make_cas
    from dac.core.config import compose
    from dac.sim.airspace import Airspace

    cfg = compose(["sim=airspace", f"cas={cas_name}", f"rate={rate:g}", f"seed={seed}",
                   *CASIM, *overrides])
    sim = Airspace(cfg, make_cas(cfg))
    k = max(1, int(round(every_s / float(cfg.sim.dt))))
    rows, t0 = [], time.perf_counter()
    while sim.t < sim.n_steps:
        sim.step()
        if sim.t % k == 0 or sim.t == sim.n_steps:
            s = sim.summary()
            rows.append({"cas": cas_name, "rate": rate, "seed": seed, "t": s["duration_s"],
                         "nmac_paper": s["nmac_paper"], "route_len_norm": s["route_len_norm"],
                         "airborne": sim.n, "wall_s": time.perf_counter() - t0})
    return pd.DataFrame(rows)


def plot(df: pd.DataFrame, figure: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cas, rate = df["cas"].iloc[0], int(df["rate"].iloc[0])
    ref = paper.performance().set_index(["metric", "cas", "rate"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, (col, label) in zip(axes, METRICS, strict=True):
        g = df.groupby("t")[col].agg(list)
        m = np.array([metrics.mean_se(v) for v in g])
        t = g.index.to_numpy()
        n = df["seed"].nunique()
        ax.plot(t, m[:, 0], color="C0", label=f"ours, CASIM mode ({n} seed{'s' * (n > 1)})")
        ax.fill_between(t, m[:, 0] - m[:, 1], m[:, 0] + m[:, 1], color="C0", alpha=0.25)
        v, se = ref.loc[(col, cas, rate), ["value", "se"]]
        ax.axhline(v, color="C3", label=f"paper {v:g} ± {se:g}")
        ax.axhspan(v - se, v + se, color="C3", alpha=0.15)
        ax.set_xlabel("horizon t (s)")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.suptitle(f"{paper.CAS_LABELS.get(cas, cas)}, rate {rate}: metrics of the run up to t")
    fig.tight_layout()
    with atomic_write(figure) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out")
    ap.add_argument("--cas", default="vicas_multi")
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--every", type=float, default=250.0, help="seconds between rows")
    ap.add_argument("--plot", help="a CSV written by --out, to draw")
    ap.add_argument("--figure", default="docs/figures/casim_rate60_curve.png")
    args, overrides = ap.parse_known_args(argv)
    overrides = [o for o in overrides if o != "--"]
    if args.plot:
        plot(pd.read_csv(args.plot), args.figure)
        return
    frames = []
    for seed in args.seeds:
        frames.append(curve(args.cas, args.rate, seed, args.every, overrides))
        last = frames[-1].iloc[-1]
        print(f"seed {seed}: t={last.t:g} NMAC {last.nmac_paper:.2f} route "
              f"{last.route_len_norm:.3f} ({last.wall_s:.0f} s)", flush=True)
        with atomic_write(args.out) as tmp:
            pd.concat(frames).to_csv(tmp, index=False)


if __name__ == "__main__":
    main()
