"""The documentation: every relative link and image of README.md, of the pages under docs/
(its subfolders included, the generated docs/figures/ left out) and of benchmarks/README.md
resolves to a file (and an anchor to a heading of that file), docs/index.md links every page,
and the README stays a short front door."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md",
         *sorted(p for p in DOCS.rglob("*.md") if (DOCS / "figures") not in p.parents),
         ROOT / "benchmarks" / "README.md"]
README_MAX_LINES = 260

_FENCE = re.compile(r"^(```|~~~)")
_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_IMG_TAG = re.compile(r"<img[^>]*\ssrc=\"([^\"]+)\"", re.I)


def _prose(text: str, inline: bool = True) -> str:
    """The text outside fenced code blocks and (`inline`) inline code: a link there is no link."""
    out, fence = [], False
    for line in text.splitlines():
        if _FENCE.match(line.lstrip()):
            fence = not fence
            continue
        out.append("" if fence else _CODE.sub("", line) if inline else line)
    return "\n".join(out)


def links(text: str) -> list[str]:
    """Targets of the markdown links, images and <img> tags of a page."""
    prose = _prose(text)
    return _LINK.findall(prose) + _IMG_TAG.findall(prose)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped, spaces to '-'."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)       # a link's text
    text = text.replace("`", "").strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """Anchors of a page's headings, repeated ones numbered as GitHub does (x, x-1, x-2)."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(text, inline=False).splitlines():
        m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        s = slug(m.group(1))
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def broken(page: Path) -> list[str]:
    """The relative links of `page` whose file, or the heading they point at, does not exist."""
    bad = []
    for target in links(page.read_text(encoding="utf-8")):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):     # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(f"{target}: no file {dest}")
        elif anchor and dest.suffix == ".md" and \
                anchor not in anchors(dest.read_text(encoding="utf-8")):
            bad.append(f"{target}: no heading #{anchor} in {dest.name}")
    return bad


def test_pages_exist():
    assert (DOCS / "index.md") in PAGES and len(PAGES) > 5
    assert any(p.parent != DOCS for p in PAGES[1:]), "the subfolders' pages are checked too"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve(page):
    assert not broken(page), "\n".join(broken(page))


def test_index_links_every_page():
    linked = {(DOCS / t.partition("#")[0]).resolve()
              for t in links((DOCS / "index.md").read_text(encoding="utf-8"))}
    unlinked = [str(p.relative_to(ROOT)) for p in PAGES[1:]
                if p != DOCS / "index.md" and p.resolve() not in linked]
    assert not unlinked, f"docs/index.md does not link {unlinked}"


def test_readme_is_short():
    n = len((ROOT / "README.md").read_text(encoding="utf-8").splitlines())
    assert n < README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES - 1})"


def test_checker_on_hand_made_pages(tmp_path):
    """The checker itself: a good link, a missing file, a missing heading, a link in code."""
    (tmp_path / "a.md").write_text("# Title\n\n## The `x`: y, z\n\n## Title\n")
    (tmp_path / "fig.png").write_bytes(b"")
    page = tmp_path / "p.md"
    page.write_text(
        "[ok](a.md) [ok](a.md#the-x-y-z) [ok](a.md#title-1) ![ok](fig.png) [web](https://x.org/n)\n"
        "`[code](nowhere.md)`\n```\n[fenced](nowhere.md)\n```\n"
        "[bad](missing.md) ![bad](missing.png) [bad](a.md#nope) [bad](#nope)\n# Here\n")
    assert broken(page) == [
        f"missing.md: no file {tmp_path / 'missing.md'}",
        f"missing.png: no file {tmp_path / 'missing.png'}",
        "a.md#nope: no heading #nope in a.md",
        "#nope: no heading #nope in p.md",
    ]
