"""benchmarks/training/training_curves.py: the per-third means that compare learning curves."""

import numpy as np
import pandas as pd

from benchmarks.training.training_curves import thirds


def _log(values, steps=9):
    """A log of 9 rows at steps 1..9 whose column `x` is `values[i]` in third i."""
    return pd.DataFrame({"step": np.arange(1, steps + 1), "x": np.repeat(values, steps // 3)})


def test_thirds_give_a_group_mean_and_its_range_and_a_lone_log_its_mean():
    """Three thirds of 3 rows each: a lone log prints its mean per third; a group of two
    prints the mean of its logs' means and their range, worked out by hand."""
    logs = {"one": [_log([1.0, 2.0, 3.0])],
            "two": [_log([1.0, 4.0, 10.0]), _log([3.0, 6.0, 20.0])]}
    table = thirds(logs, "x")
    assert list(table.columns) == ["one", "two"]
    assert list(table["one"]) == ["1", "2", "3"]
    assert list(table["two"]) == ["2 (1-3)", "5 (4-6)", "15 (10-20)"]


def test_thirds_cover_only_the_steps_every_log_has():
    """A longer log is cut at the shortest log's last step: its extra rows count nowhere."""
    short = _log([1.0, 1.0, 1.0])
    long = pd.concat([_log([1.0, 1.0, 1.0]),
                      pd.DataFrame({"step": [10, 11, 12], "x": [100.0] * 3})])
    table = thirds({"a": [short], "b": [long]}, "x")
    assert list(table["b"]) == ["1", "1", "1"]
