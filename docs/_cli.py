"""The command line's parser for the docs' CLI reference (sphinx-argparse): fvk.cli.build_parser with its help texts
escaped for reStructuredText, which would read fvk's plain-text |n| as a substitution and a lone * as emphasis."""

import argparse

from fvk.cli import build_parser


def _escape(text):
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*").replace("`", "\\`") if text else text


def _walk(p, seen):
    if id(p) in seen:
        return
    seen.add(id(p))
    p.description = _escape(p.description)
    for a in p._actions:
        a.help = _escape(a.help) if a.help not in (None, argparse.SUPPRESS) else a.help
        if isinstance(a, argparse._SubParsersAction):
            for c in a._choices_actions:
                c.help = _escape(c.help)
            for sub in a.choices.values():
                _walk(sub, seen)


def parser():
    p = build_parser()
    _walk(p, set())
    return p
