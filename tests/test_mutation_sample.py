"""benchmarks/diagnostics/mutation_sample.py: the seeded draw, the counting of mutmut's exit
codes and the Wilson interval, on a hand-made mutants/ folder."""

import json

import pytest

from benchmarks.diagnostics.mutation_sample import draw, load_meta, summarise, wilson


def write_meta(root, source, codes):
    path = root / (source + ".meta")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"exit_code_by_key": codes}))


@pytest.fixture
def meta(tmp_path):
    mod = "dac.a.x_f__mutmut_"
    write_meta(tmp_path, "dac/a.py", {f"{mod}{i}": None for i in range(1, 51)})
    # killed 1, 3; survived 0; no tests 33; timeout 36; not checked None
    write_meta(tmp_path, "dac/sub/b.py", {"b1": 1, "b2": 3, "b3": 0, "b4": 33, "b5": 36,
                                          "b6": None})
    return load_meta(tmp_path)


def test_draw_is_seeded_and_takes_k_per_file(meta):
    a = draw(meta, 10, seed=0)
    assert a == draw(meta, 10, seed=0)
    assert a != draw(meta, 10, seed=1)
    from_a = [n for n in a if n.startswith("dac.a.")]
    assert len(from_a) == 10 and len(set(from_a)) == 10
    assert sorted(n for n in a if n.startswith("b")) == ["b1", "b2", "b3", "b4", "b5", "b6"]


def test_summary_counts_each_exit_code_and_rates_the_checked(meta):
    rows = {r["module"]: r for r in summarise(meta)}
    assert set(rows) == {"dac/a.py", "dac/sub/b.py"}
    b = rows["dac/sub/b.py"]
    assert (b["mutants"], b["checked"], b["killed"], b["survived"], b["no_tests"],
            b["timeout"]) == (6, 5, 2, 1, 1, 1)
    # (2 killed + 1 timeout) of (2 + 1 survived + 1 timeout + 1 no tests)
    assert b["kill_rate"] == pytest.approx(3 / 5)
    assert rows["dac/a.py"]["checked"] == 0


def test_wilson_interval_matches_the_textbook_value():
    # 8 of 10 at 95 %: 0.490 to 0.943 (Wilson score interval, z = 1.96)
    lo, hi = wilson(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = wilson(40, 40)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.9124, abs=1e-4)


def test_report_of_one_seed_counts_only_that_draw(meta, tmp_path, monkeypatch, capsys):
    """`report --seed`: the summary restricted to the mutants that seed draws, the mutants
    column still the file's total."""
    from benchmarks.diagnostics import mutation_sample as ms

    monkeypatch.setattr(ms, "MUTANTS", tmp_path)
    names = draw(meta, 2, seed=3)
    kept = ms.restrict(meta, names)
    assert sorted(n for codes in kept.values() for n in codes) == sorted(names)
    ms.report(sample=(2, 3))
    out = capsys.readouterr().out
    row_b = next(line for line in out.splitlines() if "dac/sub/b.py" in line)
    assert row_b.startswith("| `dac/sub/b.py` | 6 | ")
    b = {r["module"]: r for r in summarise(kept)}["dac/sub/b.py"]
    assert b["mutants"] == 2
