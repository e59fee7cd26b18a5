"""The result, table and network keys of 40 configs (every CAS x five settings: each
simulator, a cell key, another table and reward weight, a preset) are the committed ones
(tests/data/keys.json): a change of layout, a new key at its default, a refactor of the key
functions must leave every cached table, network and result where it is. A deliberate key
change rewrites the file (benchmarks/diagnostics/key_snapshot.py --write) in the commit that
makes it."""

from __future__ import annotations

import json

from benchmarks.diagnostics import key_snapshot


def test_every_key_is_the_committed_one():
    want = json.loads(key_snapshot.SNAPSHOT.read_text())
    got = key_snapshot.snapshot()
    assert set(got) == set(want)
    changed = {k: (want[k], got[k]) for k in want if want[k] != got[k]}
    assert not changed, f"{len(changed)} configs changed keys, e.g. {next(iter(changed.items()))}"
