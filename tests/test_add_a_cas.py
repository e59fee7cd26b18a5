"""docs/extend/add-a-cas.md followed as a reader would: the page's factory and YAML file
written into a folder of their own (named by DAC_CONFIG_PATH, outside conf/), the page's
command run as it stands (a one-cell sweep of `python -m dac.run`), and the row checked: the
toy CAS flying COC gives exactly the row of `cas=nocas` on the same traffic, and another
advisory shows in the metrics. The files and the command are read from the page, so a step
of the walkthrough that stops working fails here."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from dac.analysis import results
from dac.core.config import CONFIG_PATH_ENV, compose, group_options
from dac.sim import run_experiment

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "extend" / "add-a-cas.md"
# a fenced block whose first line is `# file: <path>`: a file the reader writes
FILE_BLOCK = re.compile(r"^```\w*\n# file: (\S+)\n(.*?)^```", re.M | re.S)
BASH_BLOCK = re.compile(r"^```bash\n(.*?)^```", re.M | re.S)
SAME = ["nmac_paper", "nmac_events_per_fh", "route_len_norm", "flights_created",
        "flights_arrived", "mean_airborne", "locked_pairs"]


def page_files() -> dict[str, str]:
    return {path: f"# file: {path}\n{body}"
            for path, body in FILE_BLOCK.findall(PAGE.read_text(encoding="utf-8"))}


def page_command(folder: Path) -> tuple[dict[str, str], list[str]]:
    """(environment, dac.run arguments) of the page's `python -m dac.run` command."""
    blocks = [b for b in BASH_BLOCK.findall(PAGE.read_text(encoding="utf-8"))
              if "python -m dac.run" in b]
    assert len(blocks) == 1, "the page has one dac.run command"
    words = shlex.split(blocks[0].replace("<folder>", str(folder)).replace("\\\n", " "))
    at = words.index("python")
    env = dict(w.split("=", 1) for w in words[:at])
    assert words[at:at + 3] == ["python", "-m", "dac.run"]
    return env, words[at + 3:]


@pytest.fixture(scope="module")
def walkthrough(tmp_path_factory):
    """The page's files in a folder, its command run there; (folder, args, env, completed)."""
    folder = tmp_path_factory.mktemp("toy_cas")
    files = page_files()
    assert set(files) == {"dac_toy_cas.py", "cas/always.yaml"}, sorted(files)
    for path, text in files.items():
        (folder / path).parent.mkdir(parents=True, exist_ok=True)
        (folder / path).write_text(text, encoding="utf-8")
    env, args = page_command(folder)
    args = [*args, f"paths.outputs={folder / 'outputs'}"]
    out = subprocess.run([sys.executable, "-m", "dac.run", *args], cwd=ROOT,
                         env={**os.environ, **env}, capture_output=True, text=True,
                         timeout=300)
    return folder, args, env, out


def test_the_page_is_a_one_cell_sweep_of_the_toy(walkthrough):
    folder, args, env, _ = walkthrough
    assert env.get(CONFIG_PATH_ENV) == str(folder) and "-m" in args and "cas=always" in args
    assert not any("," in a for a in args), "one cell"


def test_the_sweep_flies_the_toy_and_writes_its_row(walkthrough):
    folder, _, _, out = walkthrough
    assert out.returncode == 0, out.stderr[-3000:]
    (path,) = results.parquet_files(folder / "outputs")
    assert "airspace cas=always seed=0" in out.stdout and str(path) in out.stdout
    df = pd.read_parquet(path)
    assert len(df) == 1 and df["cas"].iloc[0] == "always"
    assert results.read_config(path)["cas"]["advisory"] == "COC"


def test_always_coc_flies_what_nocas_flies(walkthrough):
    folder, args, _, out = walkthrough
    assert out.returncode == 0, out.stderr[-3000:]
    (path,) = results.parquet_files(folder / "outputs")
    toy = pd.read_parquet(path).iloc[0]
    nocas = run_experiment(compose(
        ["cas=nocas" if a == "cas=always" else a for a in args if a != "-m"])).iloc[0]
    assert toy["alert_frac"] == 0 == nocas["alert_frac"]
    assert toy["nmac_paper"] > 0, "the cell has NMACs to compare"
    assert toy[SAME].tolist() == nocas[SAME].tolist()


def test_another_advisory_shows_in_the_metrics(walkthrough, monkeypatch):
    folder, args, _, _ = walkthrough
    monkeypatch.delenv(CONFIG_PATH_ENV, raising=False)
    assert "always" not in group_options("cas")
    monkeypatch.setenv(CONFIG_PATH_ENV, str(folder))
    monkeypatch.syspath_prepend(str(folder))
    assert "always" in group_options("cas")
    cell = [a for a in args if a != "-m"]
    left = run_experiment(compose([*cell, "cas.advisory=SL"])).iloc[0]
    coc = run_experiment(compose(cell)).iloc[0]
    assert left["cas"] == "always" and left["alert_frac"] > 0 == coc["alert_frac"]
    assert left["flights_arrived"] < coc["flights_arrived"]
