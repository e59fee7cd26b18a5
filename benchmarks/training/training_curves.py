"""Compare training logs (the CSV written beside a trained network) and plot them.

    python benchmarks/training/training_curves.py OLD.log.csv NEW.log.csv --labels "old code" \
        "new code" \
        --out docs/figures/training_speed

Writes `<out>.png` (episode return, NMACs per episode, TD loss and environment steps/s against
environment steps) and `<out>_<label>.csv` copies of both logs, and prints the mean of each
curve over the steps both logs cover, in thirds (a learning-curve comparison at equal steps).

A label given to several logs makes them a group (say, three training seeds of one config):
its logs are drawn in one colour, its CSV copies numbered, and its thirds printed as the
group's mean with its smallest and largest log in brackets:

    python benchmarks/training/training_curves.py A0.csv A1.csv A2.csv B0.csv B1.csv B2.csv \
        --labels old old old new new new --out docs/figures/training_groups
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


def thirds(logs: dict[str, list[pd.DataFrame]], column: str) -> pd.DataFrame:
    """Mean of `column` per third of the steps every log covers; a group of several logs
    gives the mean of its logs' means, with their range: `mean (min-max)`."""
    end = min(log["step"].max() for group in logs.values() for log in group)
    edges = np.linspace(0, end, 4)
    rows = []
    for label, group in logs.items():
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            means = [log[(log["step"] > lo) & (log["step"] <= hi)][column].mean()
                     for log in group]
            value = (f"{np.mean(means):.4g}" if len(means) == 1 else
                     f"{np.mean(means):.4g} ({min(means):.4g}-{max(means):.4g})")
            rows.append({"log": label, "from": lo, "steps": f"{lo:.0f}-{hi:.0f}",
                         column: value})
    df = pd.DataFrame(rows).sort_values("from", kind="stable")
    table = df.pivot(index="steps", columns="log", values=column).loc[df["steps"].unique()]
    return table[list(logs)]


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

    logs: dict[str, list[pd.DataFrame]] = {}
    for lab, p in zip(args.labels, args.logs, strict=True):
        logs.setdefault(lab, []).append(pd.read_csv(p))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (col, title) in zip(axes, PANELS, strict=True):
        for g, (label, group) in enumerate(logs.items()):
            for i, log in enumerate(group):
                y = log[col].rolling(args.smooth, min_periods=1).mean()
                ax.plot(log["step"], y, label=label if i == 0 else None,
                        color=colours[g % len(colours)], lw=1.2 if len(group) == 1 else 0.8,
                        alpha=1.0 if len(group) == 1 else 0.7)
        ax.set_title(title)
        ax.set_xlabel("environment steps")
        if col == "td_loss":
            ax.set_yscale("log")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=110)
    for label, group in logs.items():
        for i, log in enumerate(group):
            suffix = "" if len(group) == 1 else f"_{i}"
            log.to_csv(out.with_name(f"{out.name}_{slug(label)}{suffix}.csv"), index=False)
    for col in ("episode_return", "nmac_per_episode", "arrival_rate"):
        print(f"\n{col}, mean per third of the common steps:")
        print(thirds(logs, col).to_string())
    for label, group in logs.items():
        walls = ", ".join(f"{log['wall_s'].max():.0f}" for log in group)
        print(f"{label}: {group[0]['step'].max()} steps in {walls} s")


if __name__ == "__main__":
    main()
