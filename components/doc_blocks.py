"""Generated blocks of a markdown document: `<!-- KIND:MARKER -->` ... `<!-- /KIND:MARKER -->`, whose content a
script writes from code or committed results and a test compares (the docs' tables, written once)."""

from __future__ import annotations

import re
from pathlib import Path


def _pattern(kind: str, marker: str) -> re.Pattern[str]:
    return re.compile(rf"(<!-- {kind}:{marker} -->\n)(.*?)\n?(<!-- /{kind}:{marker} -->)", re.S)


def block(document: Path, kind: str, marker: str) -> str | None:
    """The content between the markers, or None if the document has no such block."""
    found = _pattern(kind, marker).search(document.read_text())
    return found.group(2) if found else None


def replace(text: str, kind: str, marker: str, content: str) -> str:
    """`text` with the block's content replaced; ValueError if it has no such block."""
    pattern = _pattern(kind, marker)
    if not pattern.search(text):
        raise ValueError(f"no <!-- {kind}:{marker} --> block")
    return pattern.sub(lambda m: m.group(1) + content + "\n" + m.group(3), text)
