"""Warnings every layer may print: one line on stderr, so that stdout keeps only what a command prints."""

from __future__ import annotations

import sys


def warn(message: str) -> None:
    """One warning line on stderr (stdout keeps a command's --json rows)."""
    print(f"hiercpg: warning: {message}", file=sys.stderr, flush=True)
