"""Writes one benchmark's section of docs/benchmarks.md, leaving the other sections alone."""
from __future__ import annotations

import platform
import re
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
HEADER = (
    "# Benchmarks\n\n"
    "Each section is written by `droplet-rig bench NAME` (the command is given in the section);\n"
    "run `make bench` to refresh them all. Times are medians on the machine named in the section.\n"
)


def machine_line() -> str:
    """One line naming this machine: CPU count, processor, Python."""
    import os

    return f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}"


def update_section(name: str, markdown: str, doc: Path = DOC) -> Path:
    """Replace (or append) the section of benchmark `name` in the document; returns its path."""
    begin, end = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
    block = f"{begin}\n{markdown.strip()}\n{end}\n"
    text = doc.read_text() if doc.exists() else HEADER
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end) + r"\n?", re.S)
    text = pattern.sub(lambda _m: block, text) if pattern.search(text) else text.rstrip("\n") + "\n\n" + block
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    return doc
