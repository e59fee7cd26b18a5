"""The result, table and network keys of a fixed list of configs, as JSON: a refactor that
must change no key (a layout change, a new default-free key) compares them before and after.

    python -m benchmarks.diagnostics.key_snapshot > /tmp/before.json
    ... change the code ...
    python -m benchmarks.diagnostics.key_snapshot | diff /tmp/before.json -

tests/test_key_snapshot.py compares today's keys with the committed tests/data/keys.json;
write that file anew (`--write`) only when a key is meant to change, and say why in the
commit.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

CAS = ("nocas", "vicas_multi", "vicas_closest", "vicas_sum", "mvp", "corrected_closest",
       "corrected_sector", "corrected_attention", "corrected_closest_airspace",
       "corrected_attention_airspace")
# per CAS: each simulator, a cell key, another table, a reward weight, a preset
SETTINGS = (("sim=airspace",), ("sim=stress",), ("sim=alerts", "rate=60", "seed=3"),
            ("sim=airspace", "mdp=small", "mdp.reward.w_conflict=250.0"),
            ("sim=airspace", "experiment=frontier_smoke"))
SNAPSHOT = Path(__file__).resolve().parents[2] / "tests" / "data" / "keys.json"


def cases() -> list[list[str]]:
    return [[f"cas={c}", *s] for c in CAS for s in SETTINGS]


def snapshot() -> dict:
    """{overrides: {result_key, table_key, network_key}} of every case."""
    from dac.analysis.results import result_keys
    from dac.core.config import compose

    return {" ".join(ov): result_keys(compose(ov)) for ov in cases()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help=f"write {SNAPSHOT}")
    args = ap.parse_args(argv)
    text = json.dumps(snapshot(), indent=1, sort_keys=True) + "\n"
    if args.write:
        SNAPSHOT.write_text(text)
        print(f"wrote {SNAPSHOT} ({len(cases())} configs)")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
