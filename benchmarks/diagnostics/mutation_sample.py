"""Each module's mutation kill rate, estimated from a seeded random sample of its mutants.

    python -m benchmarks.diagnostics.mutation_sample run --per-module 40 --seed 0 [--max-children 2]
    python -m benchmarks.diagnostics.mutation_sample report [--seed 0] [--survivors] [--all]

mutmut ([tool.mutmut] in pyproject.toml: the modules the headline rests on and the fast tests
that cover them) makes about 6,000 mutants of those modules; running every one takes many
hours on a 2-core machine (`make mutate`). `run` generates them all (mutmut's first step,
including its one pass over the selected tests to record which tests reach which function),
draws `--per-module` mutant names per source file with numpy's generator seeded by `--seed`
(the names sorted first, so the same code and seed draw the same mutants), and has mutmut
check just those. `report` reads mutmut's results (`mutants/**/*.meta`) of the `--seed`
sample (`--all`: every mutant checked so far) and prints, per file, the mutants, the sampled
and checked ones, killed, survived, not reached by any selected test ("no tests"), timeouts,
and the kill rate of the checked ones with a 95 % Wilson interval
(timeouts count as killed, "no tests" as not killed).
`--survivors` lists the surviving mutant names (`mutmut show <name>` prints each diff).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

MUTANTS = Path("mutants")
# mutmut 3.10's exit codes (mutmut.stats.status_by_exit_code), by the statuses reported here
KILLED = {1, 3, 37}
SURVIVED = {0}
NO_TESTS = {5, 33}
TIMEOUT = {36, -24, 24, 152, 255}


def mutmut() -> str:
    return str(Path(sys.executable).with_name("mutmut"))


def load_meta(root: Path | None = None) -> dict[str, dict[str, int | None]]:
    """Source file (relative, e.g. dac/cas/mvp.py) -> {mutant name: exit code or None}."""
    root = MUTANTS if root is None else root
    out = {}
    for meta in sorted(root.rglob("*.py.meta")):
        source = meta.relative_to(root).as_posix()[: -len(".meta")]
        out[source] = json.loads(meta.read_text())["exit_code_by_key"]
    return out


def draw(meta: dict[str, dict], per_module: int, seed: int) -> list[str]:
    """`per_module` mutant names per source file (all of a smaller file), seeded."""
    rng = np.random.default_rng(seed)
    names = []
    for source in sorted(meta):
        keys = sorted(meta[source])
        k = min(per_module, len(keys))
        names += [keys[i] for i in sorted(rng.choice(len(keys), size=k, replace=False))]
    return names


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def summarise(meta: dict[str, dict]) -> list[dict]:
    rows = []
    for source in sorted(meta):
        codes = list(meta[source].values())
        checked = [c for c in codes if c is not None]
        killed = sum(c in KILLED for c in checked)
        survived = sum(c in SURVIVED for c in checked)
        no_tests = sum(c in NO_TESTS for c in checked)
        timeout = sum(c in TIMEOUT for c in checked)
        # a timeout counts as killed (as mutmut's score); a mutant no selected test reaches
        # counts as not killed
        tested = killed + survived + timeout + no_tests
        lo, hi = wilson(killed + timeout, tested)
        rows.append({"module": source, "mutants": len(codes), "checked": len(checked),
                     "killed": killed, "survived": survived, "no_tests": no_tests,
                     "timeout": timeout,
                     "kill_rate": (killed + timeout) / tested if tested else math.nan,
                     "ci_lo": lo, "ci_hi": hi})
    return rows


def restrict(meta: dict[str, dict], names: list[str]) -> dict[str, dict]:
    """`meta` with only the mutants in `names` (one seed's sample); every file kept."""
    keep = set(names)
    return {src: {k: v for k, v in codes.items() if k in keep} for src, codes in meta.items()}


def report(survivors: bool = False, sample: tuple[int, int] | None = None) -> None:
    """The table of `summarise`; `sample` = (per_module, seed): only that draw's mutants."""
    meta = load_meta()
    if not meta:
        sys.exit(f"no mutmut results under {MUTANTS}/: "
                 "run `python -m benchmarks.diagnostics.mutation_sample run` first")
    totals = {src: len(codes) for src, codes in meta.items()}
    if sample is not None:
        meta = restrict(meta, draw(meta, *sample))
    print("| module | mutants | checked | killed | survived | no tests | timeout | kill rate "
          "(95 % interval) |\n|---|---|---|---|---|---|---|---|")
    for r in summarise(meta):
        r["mutants"] = totals[r["module"]]
        if not r["mutants"]:
            continue
        rate = ("-" if math.isnan(r["kill_rate"]) else
                f"{100 * r['kill_rate']:.0f} % ({100 * r['ci_lo']:.0f}-{100 * r['ci_hi']:.0f})")
        print(f"| `{r['module']}` | {r['mutants']} | {r['checked']} | {r['killed']} | "
              f"{r['survived']} | {r['no_tests']} | {r['timeout']} | {rate} |")
    if survivors:
        for source in sorted(meta):
            for name, code in sorted(meta[source].items()):
                if code in SURVIVED or code in NO_TESTS:
                    status = "survived" if code in SURVIVED else "no tests"
                    print(f"{status}\t{name}")


def run(per_module: int, seed: int, max_children: int) -> None:
    if not load_meta():
        # generation and the stats pass happen before mutmut filters by name: a name that
        # matches no mutant runs those two steps, then stops on its "nothing matches" check
        print("generating the mutants and recording which tests reach them ...", flush=True)
        done = subprocess.run([mutmut(), "run", "generate-only-no-such-mutant"],
                              capture_output=True, text=True)
        if not load_meta():
            sys.exit("mutmut generated no mutants:\n" + (done.stdout + done.stderr)[-3000:])
    meta = load_meta()
    names = draw(meta, per_module, seed)
    print(f"checking {len(names)} sampled mutants of {len(meta)} files", flush=True)
    subprocess.run([mutmut(), "run", "--max-children", str(max_children), *names], check=False)
    report(sample=(per_module, seed))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("run", "report"))
    ap.add_argument("--per-module", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--survivors", action="store_true")
    ap.add_argument("--all", action="store_true",
                    help="report: every checked mutant, not just the --seed sample's")
    args = ap.parse_args(argv)
    if args.what == "run":
        run(args.per_module, args.seed, args.max_children)
    else:
        report(args.survivors, None if args.all else (args.per_module, args.seed))


if __name__ == "__main__":
    main()
