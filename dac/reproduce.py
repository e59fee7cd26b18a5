"""Every experiment the pages cite, from empty, stage by stage (`make reproduce`).

    python -m dac.reproduce --plan                 # each stage, its commands, estimate, status
    python -m dac.reproduce                        # run what is not done, export, pages
    python -m dac.reproduce --only paper,frontier  # some stages
    python -m dac.reproduce -- hydra/launcher=ray  # every dac.* command on a cluster launcher

The stages are `conf/reproduce.yaml`. A stage is done when its export (`results/<name>/`)
is committed and a sample of its rows' result keys still match today's code
(`dac.publish.stale_rows`); otherwise its commands run (each resumes: a rerun skips finished
cells), its sources are exported, and at the end every page is regenerated. The wall time
of each stage is printed and written into its manifest.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from dac import publish
from dac.analysis import tables
from dac.core.config import CONF_DIR, PROJECT_ROOT, ConfigError, paths

STAGES_FILE = CONF_DIR / "reproduce.yaml"


def stages(path: Path = STAGES_FILE) -> list[dict]:
    data = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    return list(data["stages"])


def _lookup(ref: str, results: Path) -> str:
    """`paper.chosen_w_c.corrected_closest` -> the value in results/paper/manifest.json
    (its `wc_selection` entry holds chosen_w_c)."""
    name, *keys = ref.split(".")
    m = json.loads((tables.experiment_dir(name, results) / tables.MANIFEST).read_text())
    value = m.get("wc_selection", {}) if keys and keys[0] == "chosen_w_c" else m
    for k in keys:
        if not isinstance(value, dict) or k not in value:
            raise ConfigError(f"{{{ref}}}: not in results/{name}/{tables.MANIFEST}")
        value = value[k]
    return f"{value:g}" if isinstance(value, float) else str(value)


def command_argv(cmd: str, results: Path, launcher: list[str]) -> list[str] | None:
    """The argv of one stage command ({refs} filled from committed exports; `python` -> this
    interpreter; the launcher overrides after a dac.* command); None while a ref's export
    is not there yet (an earlier stage has not run)."""
    import re

    try:
        text = re.sub(r"\{([\w.]+)\}", lambda m: _lookup(m.group(1), results), cmd)
    except Exception:
        return None
    argv = shlex.split(text)
    if argv[0] == "python":
        argv[0] = sys.executable
    if len(argv) > 2 and argv[1] == "-m" and argv[2].startswith("dac."):
        argv += launcher
    return argv


def status(stage: dict, results: Path) -> str:
    """"done", "stale: <why>" or "to run"."""
    if not (results / stage["name"] / tables.MANIFEST).exists():
        return "to run"
    stale = publish.stale_rows(stage["name"], root=results)
    return f"stale: {len(stale)} sampled rows' keys changed" if stale else "done"


def plan(selected: list[dict], results: Path, launcher: list[str]) -> float:
    total = 0.0
    for s in selected:
        st = status(s, results)
        est = float(s["estimate_h"])
        total += 0.0 if st == "done" else est
        print(f"[{s['name']}] {st}; estimate {est:g} h: {s['what']}")
        for c in s["commands"]:
            argv = command_argv(c, results, launcher)
            shown = shlex.join(argv).replace(sys.executable, "python") if argv else \
                f"{c}   (after the stage whose export it reads)"
            print(f"    {shown}")
        print(f"    -> python -m dac.publish export {s['name']} --from "
              f"{' --from '.join(s['sources'])}")
    print(f"estimate to run: {total:.1f} h here (estimates from the pages' stage times; "
          "then python -m dac.publish pages)")
    return total


def run_stage(stage: dict, results: Path, launcher: list[str]) -> float:
    t0 = time.perf_counter()
    for c in stage["commands"]:
        argv = command_argv(c, results, launcher)
        if argv is None:
            raise ConfigError(f"stage {stage['name']}: {c!r} reads an export that is not "
                              "there; run the stage it names first")
        print(f"[{stage['name']}] {shlex.join(argv)}", flush=True)
        subprocess.run(argv, cwd=PROJECT_ROOT, check=True)
    outputs = paths()["outputs"]
    wall = round(time.perf_counter() - t0, 1)
    publish.export(stage["name"], [outputs / s for s in stage["sources"]],
                   paths()["artifacts"], stage["commands"], root=results,
                   extra={"stage_wall_s": wall})
    return wall


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    launcher = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(prog="python -m dac.reproduce", description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plan", action="store_true", help="print the stages; run nothing")
    ap.add_argument("--only", default="", help="comma-separated stage names")
    args = ap.parse_args(argv)
    all_stages = stages()
    names = [n for n in args.only.split(",") if n]
    unknown = sorted(set(names) - {s["name"] for s in all_stages})
    if unknown:
        print(f"error: --only {','.join(unknown)}: no such stage; stages: "
              f"{', '.join(s['name'] for s in all_stages)}", file=sys.stderr)
        return 2
    selected = [s for s in all_stages if not names or s["name"] in names]
    results = tables.RESULTS_DIR
    if args.plan:
        plan(selected, results, launcher)
        return 0
    try:
        for s in selected:
            if status(s, results) == "done":
                print(f"[{s['name']}] done (committed, keys match)", flush=True)
                continue
            print(f"[{s['name']}] {time.strftime('%H:%M:%S')} start", flush=True)
            wall = run_stage(s, results, launcher)
            print(f"[{s['name']}] done in {wall / 3600:.2f} h", flush=True)
    except (ConfigError, subprocess.CalledProcessError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return publish.render_pages(PROJECT_ROOT, results, check=False)


def cli() -> None:
    sys.exit(main())


if __name__ == "__main__":
    cli()
