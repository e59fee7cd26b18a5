"""Generated blocks of the Markdown pages: every table of experiment numbers in README.md and
docs/ sits between markers and is written by code (`dac.publish pages`) from the committed
results under `results/`.

    <!-- dac:table paper/nmac -->
    | CAS | 5 | 10 | ... |          (written by the generator named `paper/nmac`)
    <!-- /dac:table -->

A table that was copied by hand from results no longer kept stands between
`<!-- dac:legacy why -->` and `<!-- /dac:legacy -->` until it is regenerated; a table of
numbers outside both kinds of block is an error (`stray_tables`), so no hand-typed number
can creep back in unnoticed.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

# markers stand on lines of their own (a marker quoted in prose or code is no marker)
BLOCK = re.compile(r"^(<!-- dac:table (?P<name>[\w./-]+) -->\n)(?P<body>.*?)"
                   r"^(<!-- /dac:table -->)$", re.S | re.M)
LEGACY = re.compile(r"^<!-- dac:legacy[^>]*-->$.*?^<!-- /dac:legacy -->$", re.S | re.M)
_OPEN = re.compile(r"^<!-- dac:table ", re.M)
_CLOSE = re.compile(r"^<!-- /dac:table -->$", re.M)
_FENCE = re.compile(r"^\s*(```|~~~)")
# a number with a fractional part (12.07, 0.36 ± 0.03, 1.5x): what makes a table "numbers"
_DECIMAL = re.compile(r"(?<![\w.])\d+\.\d+")


class PageError(ValueError):
    """A page that cannot be generated: an unknown generator, a malformed block."""


@dataclass(frozen=True)
class Stray:
    """A table of numbers outside every generated or legacy block: `line` is 1-based."""
    page: str
    line: int
    text: str


def block_names(text: str) -> list[str]:
    """Names of the generated blocks of a page, in order."""
    return [m.group("name") for m in BLOCK.finditer(text)]


def render(text: str, generators: Mapping[str, Callable[[], str]]) -> str:
    """`text` with every generated block's body replaced by its generator's output (one
    trailing newline); an unknown name raises PageError naming it and the known ones."""
    unknown = sorted(set(block_names(text)) - set(generators))
    if unknown:
        raise PageError(f"no generator for block(s) {', '.join(unknown)}; known: "
                        f"{', '.join(sorted(generators))}")
    opened, closed = len(_OPEN.findall(text)), len(_CLOSE.findall(text))
    if opened != closed or opened != len(block_names(text)):
        raise PageError(f"{opened} opening and {closed} closing dac:table markers, "
                        f"{len(block_names(text))} well-formed blocks")
    cache: dict[str, str] = {}

    def body(m: re.Match) -> str:
        name = m.group("name")
        if name not in cache:
            cache[name] = generators[name]().rstrip("\n") + "\n"
        return m.group(1) + cache[name] + m.group(4)

    return BLOCK.sub(body, text)


def _masked(text: str) -> list[str]:
    """The page's lines with generated blocks, legacy blocks and fenced code blanked (line
    numbers kept)."""
    def blank(m: re.Match) -> str:
        return "\n" * m.group(0).count("\n")

    text = LEGACY.sub(blank, BLOCK.sub(blank, text))
    out, fence = [], False
    for line in text.split("\n"):
        if _FENCE.match(line):
            fence = not fence
            out.append("")
            continue
        out.append("" if fence else line)
    return out


def stray_tables(text: str, page: str = "") -> list[Stray]:
    """The first line of every Markdown table holding a decimal number outside generated
    and legacy blocks (and outside fenced code)."""
    lines, out, i = _masked(text), [], 0
    while i < len(lines):
        if not lines[i].lstrip().startswith("|"):
            i += 1
            continue
        start = i
        while i < len(lines) and lines[i].lstrip().startswith("|"):
            i += 1
        rows = lines[start:i]
        if len(rows) >= 2 and any(_DECIMAL.search(r) for r in rows):
            out.append(Stray(page, start + 1, rows[0].strip()[:80]))
    return out


def legacy_blocks(text: str) -> list[str]:
    """The reasons given by the page's legacy blocks (hand-copied tables still to regenerate)."""
    return [m.group(0).split("-->", 1)[0].removeprefix("<!-- dac:legacy").strip()
            for m in LEGACY.finditer(text)]


def pages(root: Path) -> list[Path]:
    """The pages that may hold generated blocks: README.md and every docs/**/*.md but the
    reports under docs/figures/ (written whole by `dac.report`)."""
    root = Path(root)
    return [root / "README.md", *sorted(p for p in (root / "docs").rglob("*.md")
                                        if "figures" not in p.relative_to(root / "docs").parts)]
