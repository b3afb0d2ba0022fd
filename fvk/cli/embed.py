"""The tables the docs quote, re-made in place by the commands that own them.

A Markdown page marks a generated block with the command that prints it::

    <!-- fvk paper table --headline -->
    | g | ... |
    <!-- end -->

``fvk paper embed`` runs each marked command (in this process, on the committed data) and writes its output
between the markers; ``--check`` changes nothing and lists the blocks that differ (exit 1).  Only commands whose
output depends on committed data alone belong in a marker (not ``fvk paper budget``, which times the step).
"""

from __future__ import annotations

import contextlib
import glob
import io
import os
import re
import shlex

#: an embedded block: the opening marker with its command, the text, the closing marker
BLOCK = re.compile(r"(<!-- (fvk [^\n]*?) -->\n)(.*?)(<!-- end -->)", re.S)


def default_pages(root=""):
    """README.md, every Markdown page under docs/ (the build folder left out) and the published results' READMEs."""
    pages = [os.path.join(root, "README.md")] + sorted(glob.glob(os.path.join(root, "docs", "**", "*.md"),
                                                                 recursive=True)) \
        + sorted(glob.glob(os.path.join(root, "results", "**", "README.md"), recursive=True))
    return [p for p in pages if os.path.exists(p) and "_build" not in p.split(os.sep)]


def output_of(command: str) -> str:
    """What ``command`` (an ``fvk ...`` command line) prints, run in this process."""
    from fvk.cli import main

    argv = shlex.split(command)[1:]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    if rc:
        raise ValueError(f"{command!r} failed (exit {rc}): {err.getvalue().strip()}")
    return out.getvalue()


def refresh(text: str, cache: dict | None = None) -> tuple[str, list[str]]:
    """``text`` with every block re-made, and the commands whose block changed."""
    cache = {} if cache is None else cache
    changed = []

    def one(m):
        cmd = m.group(2)
        if cmd not in cache:
            cache[cmd] = output_of(cmd)
        new = cache[cmd] if cache[cmd].endswith("\n") else cache[cmd] + "\n"
        if new != m.group(3):
            changed.append(cmd)
        return m.group(1) + new + m.group(4)

    return BLOCK.sub(one, text), changed


def run(a) -> int:
    pages = a.pages or default_pages()
    stale, cache, blocks = [], {}, 0
    for page in pages:
        with open(page, encoding="utf-8") as f:
            text = f.read()
        blocks += len(BLOCK.findall(text))
        new, changed = refresh(text, cache)
        stale += [f"{page}: {c}" for c in changed]
        if changed and not a.check:
            from fvk.io import write_text

            write_text(page, new)
    if a.check:
        for s in stale:
            print(f"differs: {s}")
        print(f"fvk paper embed: {blocks} blocks in {len(pages)} pages, {len(stale)} differ")
        return 1 if stale else 0
    print(f"fvk paper embed: {blocks} blocks in {len(pages)} pages, {len(stale)} re-made")
    return 0
