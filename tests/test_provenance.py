"""Provenance of result rows: the commit and dirty flag of the code that flew them, kept out
of every key, and the note a report prints when one table mixes code states."""

from __future__ import annotations

import subprocess

import pandas as pd

from dac import __version__
from dac.analysis import results
from dac.analysis.summary import code_states, code_states_note
from dac.core import provenance
from dac.core.config import compose


def _git(root, *args):
    subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True)


def _repo(tmp_path):
    root = tmp_path / "checkout"
    (root / "dac").mkdir(parents=True)
    (root / "dac" / "m.py").write_text("x = 1\n")
    (root / "notes.txt").write_text("not code\n")
    _git(root, "init", "-q")
    _git(root, "add", ".")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    return root, head


def test_a_clean_checkout_gives_its_commit_and_not_dirty(tmp_path):
    root, head = _repo(tmp_path)
    assert provenance.read_code_state(root) == {"code_commit": head, "code_dirty": False,
                                                "dac_version": __version__}


def test_a_changed_or_new_code_file_is_dirty_and_a_non_code_file_is_not(tmp_path):
    root, head = _repo(tmp_path)
    (root / "notes.txt").write_text("edited, but not code\n")
    assert provenance.read_code_state(root)["code_dirty"] is False
    (root / "dac" / "m.py").write_text("x = 2\n")
    state = provenance.read_code_state(root)
    assert state["code_commit"] == head and state["code_dirty"] is True
    _git(root, "checkout", "--", "dac/m.py")
    (root / "dac" / "new.py").write_text("y = 1\n")           # untracked code counts too
    assert provenance.read_code_state(root)["code_dirty"] is True


def test_outside_a_checkout_the_commit_is_unknown(tmp_path):
    state = provenance.read_code_state(tmp_path)
    assert state["code_commit"] == provenance.UNKNOWN and state["code_dirty"] is False


def test_rows_carry_the_code_state_and_it_changes_no_key(monkeypatch):
    cfg = compose(["cas=vicas_multi", "sim=airspace"])
    keys = results.result_keys(cfg)
    rows = []
    for commit in ("a" * 40, "b" * 40):
        monkeypatch.setattr(results, "code_state",
                            lambda c=commit: {"code_commit": c, "code_dirty": False,
                                              "dac_version": "9.9", "numpy_avx512": False})
        df = results.with_config_columns(pd.DataFrame({"x": [1.0]}), {"cas": "vicas_multi"},
                                         [], results.result_keys(cfg))
        rows.append(df)
        assert results.result_keys(cfg) == keys
    assert [r["code_commit"].iloc[0] for r in rows] == ["a" * 40, "b" * 40]
    assert rows[0]["result_key"].iloc[0] == rows[1]["result_key"].iloc[0] == keys["result_key"]
    assert set(provenance.PROVENANCE_COLUMNS) <= set(rows[0].columns)


def test_the_note_names_every_code_state_and_is_silent_for_one_clean_commit():
    one = pd.DataFrame({"code_commit": ["c1"] * 3, "code_dirty": [False] * 3})
    assert code_states_note(one) == ""
    mixed = pd.DataFrame({"code_commit": ["c1", "c1", "c2"], "code_dirty": [False, False, True]})
    note = code_states_note(mixed)
    assert "more than one code state" in note and "c1: 2 rows" in note
    assert "c2 (dirty): 1 rows" in note
    dirty = pd.DataFrame({"code_commit": ["c1"], "code_dirty": [True]})
    assert "differed from its commit" in code_states_note(dirty)
    old = pd.DataFrame({"x": [1, 2]})                          # rows from before provenance
    assert code_states(old).to_dict("records") == [
        {"code_commit": "unrecorded", "code_dirty": False, "rows": 2}]
