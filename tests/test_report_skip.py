"""`dac.report` skips a notebook whose inputs have not changed since it last ran without
error, and renders it again when a result, the notebook or `--force` says so."""

from __future__ import annotations

import json
import os

import pytest

pytest.importorskip("nbclient")
pytest.importorskip("jupytext")

from dac import report  # noqa: E402


def _render(results, figures, capsys, *extra):
    rc = report.main(["--results", str(results), "--figures", str(figures), "--only",
                      "02_alerts", "--inprocess", *extra])
    out = capsys.readouterr().out
    return rc, out, json.loads((figures / "report.json").read_text())


def test_unchanged_inputs_skip_and_a_changed_result_renders_again(tmp_path, capsys,
                                                                   monkeypatch):
    from test_notebooks import write_synthetic_results

    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("DAC_ARTIFACTS", str(tmp_path / "no-artifacts"))
    results = write_synthetic_results(tmp_path / "results")
    figures = tmp_path / "figures"
    rc, out, summary = _render(results, figures, capsys)
    assert rc == 0 and "--- 02_alerts ..." in out and "up to date" not in out
    wrote = summary[0]["wrote"]
    assert wrote and all(os.path.exists(w) for w in wrote)
    stamps = {w: os.stat(w).st_mtime_ns for w in wrote}

    # nothing changed: skipped, its files untouched, still listed in report.json
    rc, out, summary = _render(results, figures, capsys)
    assert rc == 0 and "--- 02_alerts: up to date" in out
    assert summary[0]["wrote"] == wrote and summary[0]["up_to_date"] is True
    assert {w: os.stat(w).st_mtime_ns for w in wrote} == stamps

    # --force renders it again
    rc, out, _ = _render(results, figures, capsys, "--force")
    assert "--- 02_alerts ..." in out

    # a result file rewritten (size or mtime changes): rendered again
    alerts = sorted(results.rglob("alerts.parquet"))[0]
    alerts.write_bytes(alerts.read_bytes())
    os.utime(alerts, ns=(os.stat(alerts).st_atime_ns, os.stat(alerts).st_mtime_ns + 10**9))
    rc, out, _ = _render(results, figures, capsys)
    assert "--- 02_alerts ..." in out

    # a file it wrote is gone: rendered again
    _render(results, figures, capsys)
    os.unlink(wrote[0])
    rc, out, _ = _render(results, figures, capsys)
    assert "--- 02_alerts ..." in out and os.path.exists(wrote[0])

    # another query is another input
    rc, out, _ = _render(results, figures, capsys, "--query", "seed == 0")
    assert "--- 02_alerts ..." in out


def test_bad_jobs_is_refused_naming_the_option(tmp_path, capsys):
    from test_notebooks import write_synthetic_results

    results = write_synthetic_results(tmp_path / "results")
    rc = report.main(["--results", str(results), "--figures", str(tmp_path / "f"), "--jobs",
                      "0"])
    assert rc == 2 and "--jobs 0: must be >= 1" in capsys.readouterr().err
