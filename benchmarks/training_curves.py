"""Compare training logs (the CSV written beside a trained network) and plot them.

    python benchmarks/training_curves.py OLD.log.csv NEW.log.csv --labels "old code" "new code" \
        --out docs/figures/training_speed

Writes `<out>.png` (episode return, NMACs per episode, TD loss and environment steps/s against
environment steps) and `<out>_<label>.csv` copies of both logs, and prints the mean of each
curve over the steps both logs cover, in thirds (a learning-curve comparison at equal steps).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np
import pandas as pd

PANELS = (("episode_return", "episode return"), ("nmac_per_episode", "NMACs per episode"),
          ("td_loss", "TD loss"), ("steps_per_s", "environment steps / s"))


def slug(label: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")


def thirds(logs: dict[str, pd.DataFrame], column: str) -> pd.DataFrame:
    """Mean of `column` per third of the steps both logs cover."""
    end = min(log["step"].max() for log in logs.values())
    edges = np.linspace(0, end, 4)
    rows = []
    for label, log in logs.items():
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            part = log[(log["step"] > lo) & (log["step"] <= hi)][column]
            rows.append({"log": label, "from": lo, "steps": f"{lo:.0f}-{hi:.0f}",
                         column: part.mean()})
    df = pd.DataFrame(rows).sort_values("from", kind="stable")
    return df.pivot(index="steps", columns="log", values=column).loc[df["steps"].unique()]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("logs", nargs="+")
    ap.add_argument("--labels", nargs="+", default=["old", "new"])
    ap.add_argument("--out", default="docs/figures/training_speed")
    ap.add_argument("--smooth", type=int, default=5, help="rolling mean over this many rows")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    logs = {lab: pd.read_csv(p) for lab, p in zip(args.labels, args.logs, strict=True)}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.4))
    for ax, (col, title) in zip(axes, PANELS, strict=True):
        for label, log in logs.items():
            y = log[col].rolling(args.smooth, min_periods=1).mean()
            ax.plot(log["step"], y, label=label, lw=1.2)
        ax.set_title(title)
        ax.set_xlabel("environment steps")
        if col == "td_loss":
            ax.set_yscale("log")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=110)
    for label, log in logs.items():
        log.to_csv(out.with_name(f"{out.name}_{slug(label)}.csv"), index=False)
    for col in ("episode_return", "nmac_per_episode", "arrival_rate"):
        print(f"\n{col}, mean per third of the common steps:")
        print(thirds(logs, col).to_string(float_format=lambda v: f"{v:.4g}"))
    for label, log in logs.items():
        print(f"{label}: {log['step'].max()} steps in {log['wall_s'].max():.0f} s")


if __name__ == "__main__":
    main()
