"""Each command that had no test from a fresh interpreter starts as a user types it
(`python -m dac.<command>`): its module imports, its console entry parses the line and exits
with the right code. The other commands' fresh-process tests: `dac.run`
(tests/test_run.py::test_cli_writes_one_parquet_with_columns_and_config and the concurrency and
SIGTERM tests of tests/test_entry.py), `dac.solve`
(test_entry.py::test_no_progress_bars_in_piped_output), `dac.train`
(test_newuser_flow.py::test_ctrl_c_in_a_training_is_one_line_and_keeps_its_checkpoint),
`dac.study` (test_entry.py::test_sigterm_ends_a_study_and_its_stage_command), `dac.report`
(test_newuser.py::test_report_to_unwritable_figures_is_one_line), `dac.replay`
(test_replay.py::test_cli_bad_run_override_fails_clearly)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("module, args, code, expect", [
    ("dac.frontier", ["--help"], 0, "python -m dac.frontier"),
    ("dac.publish", ["--help"], 0, "python -m dac.publish"),
    ("dac.reproduce", ["--only", "bogus"], 2, "error: --only bogus: no such stage"),
])
def test_a_fresh_command_starts_and_exits_as_told(module, args, code, expect, tmp_path):
    import os

    env = dict(os.environ, DAC_OUTPUTS=str(tmp_path))
    out = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == code, out.stdout[-2000:] + out.stderr[-2000:]
    assert expect in out.stdout + out.stderr
    assert "Traceback" not in out.stderr
    if code == 2:
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr
