"""argparse types the command-line tools share: the error names what was expected.

``type=seconds`` for a timeout, ``type=count`` for a number of things,
``type=positive`` for a factor; argparse turns the ArgumentTypeError into
``script.sh: error: argument --timeout: must be a finite time > 0 s, got '-1'``
and exit code 2.
"""
from __future__ import annotations

import argparse
import math


def positive(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def seconds(text: str) -> float:
    """A finite time > 0 s."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a time in s, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite time > 0 s, got {text!r}")
    return value


def count(text: str) -> int:
    """A whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value
