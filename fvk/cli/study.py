"""``fvk study KIND``: the numerical studies (error against run time, stability, estimators)."""

from __future__ import annotations


def add_commands(sub):
    pass
