#!/usr/bin/env python3
"""Checks that every relative link in the documentation resolves.

  tests/docs/check_links.py [FILE.md ...]

Without arguments it checks README.md, docs/*.md, fuzz/README.md and tests/reference/README.md.
For each Markdown link or image (`[text](target)`, `![alt](target)`, `[text]: target`) and
each HTML `href`/`src`, outside code blocks and code spans, whose target is not a URL:

- the file or folder it names must exist (relative to the linking file; a leading `/` is the
  repository root, as on GitHub);
- an `#anchor` must match a heading in the target Markdown file, by GitHub's slug rule
  (lower case; punctuation other than `-` and `_` dropped; spaces to `-`; a repeated heading
  gets `-1`, `-2`, ...), or an explicit `<a id="...">`/`<a name="...">` there.

Prints `file:line: ...` for every broken link and exits 1 if there is any. Python 3 standard
library only.
"""

from __future__ import annotations

import re
import sys
import unicodedata
from pathlib import Path
from urllib.parse import unquote

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_FILES = ["README.md", "docs/*.md", "fuzz/README.md", "tests/reference/README.md"]

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
CLOSING_FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})[ \t]*$")
HEADING = re.compile(r"^ {0,3}(#{1,6})[ \t]+(.*?)[ \t]*#*[ \t]*$")
# [text](target "title") and ![alt](target); text may hold one level of brackets.
INLINE_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^()\s<>]*(?:\([^()\s]*\)[^()\s<>]*)*)>?(?:\s+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?\s*\)")
REFERENCE_DEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")
HTML_LINK = re.compile(r"""<(?:a|img)\b[^>]*?\b(?:href|src)\s*=\s*["']([^"']*)["']""", re.I)
HTML_ANCHOR = re.compile(r"""<a\b[^>]*?\b(?:id|name)\s*=\s*["']([^"']+)["']""", re.I)
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
URL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading's text (github-slugger's rule)."""
    text = heading
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links and images: their text
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML tags
    text = text.replace("`", "").replace("*", "")
    text = re.sub(r"(?<!\w)_+|_+(?!\w)", "", text)  # _emphasis_, not snake_case
    text = text.strip().lower()
    kept = []
    for ch in text:
        category = unicodedata.category(ch)
        if ch in "-_ " or category[0] in "LN" or category == "Mn":
            kept.append(ch)
    return "".join(kept).replace(" ", "-")


def without_code(lines: list[str], blank_spans: bool = True) -> list[tuple[int, str]]:
    """(line number, text) for each line outside fenced code, with code spans blanked unless
    `blank_spans` is false (headings keep theirs: a slug includes a code span's text)."""
    out = []
    fence = None
    for number, line in enumerate(lines, 1):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            continue
        if fence is not None:
            close = CLOSING_FENCE.match(line)
            if close and close.group(1)[0] == fence[0] and len(close.group(1)) >= len(fence):
                fence = None
            continue
        out.append((number, CODE_SPAN.sub(lambda s: " " * len(s.group(0)), line) if blank_spans else line))
    return out


_anchor_cache: dict[Path, set[str]] = {}


def anchors_of(path: Path) -> set[str]:
    if path not in _anchor_cache:
        lines = path.read_text(encoding="utf-8").splitlines()
        seen: dict[str, int] = {}
        anchors: set[str] = set()
        for _, line in without_code(lines, blank_spans=False):
            for m in HTML_ANCHOR.finditer(line):
                anchors.add(m.group(1))
            h = HEADING.match(line)
            if not h:
                continue
            slug = github_slug(h.group(2))
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            anchors.add(slug if n == 0 else f"{slug}-{n}")
        _anchor_cache[path] = anchors
    return _anchor_cache[path]


def targets(line: str):
    for pattern in (INLINE_LINK, HTML_LINK):
        for m in pattern.finditer(line):
            yield m.group(1)
    m = REFERENCE_DEF.match(line)
    if m:
        yield m.group(1)


def check(path: Path) -> list[str]:
    problems = []
    rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    for number, line in without_code(path.read_text(encoding="utf-8").splitlines()):
        for target in targets(line):
            if not target or URL.match(target):
                continue
            file_part, _, anchor = target.partition("#")
            file_part = unquote(file_part)
            if file_part.startswith("/"):
                dest = ROOT / file_part.lstrip("/")
            elif file_part:
                dest = path.parent / file_part
            else:
                dest = path
            where = f"{rel}:{number}"
            if not dest.exists():
                problems.append(f"{where}: `{target}`: no such file or folder {dest.relative_to(ROOT) if dest.resolve().is_relative_to(ROOT) else dest}")
                continue
            if anchor:
                if dest.is_dir() or dest.suffix.lower() != ".md":
                    problems.append(f"{where}: `{target}`: an anchor into a file that is not Markdown")
                elif unquote(anchor) not in anchors_of(dest.resolve()):
                    problems.append(f"{where}: `{target}`: no heading with the anchor #{anchor} in {dest.resolve().relative_to(ROOT)}")
    return problems


def main(argv: list[str]) -> int:
    if argv:
        files = [Path(a).resolve() for a in argv]
    else:
        files = sorted({p.resolve() for pattern in DEFAULT_FILES for p in ROOT.glob(pattern)})
    problems = []
    for path in files:
        if not path.is_file():
            problems.append(f"{path}: no such file")
            continue
        problems.extend(check(path))
    for p in problems:
        print(p)
    if problems:
        print(f"check_links: {len(problems)} broken link(s) in {len(files)} file(s)")
        return 1
    print(f"check_links: every link resolves in {len(files)} file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
