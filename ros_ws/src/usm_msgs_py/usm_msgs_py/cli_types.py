"""argparse types the command-line tools share: the error names what was expected.

``type=seconds`` for a timeout, ``type=count`` for a number of things,
``type=positive`` for a factor; argparse turns the ArgumentTypeError into
``script.sh: error: argument --timeout: must be a finite time > 0 s, got '-1'``
and exit code 2.
"""
from __future__ import annotations

import argparse
import math


def _finite_above_zero(text: str, not_a_number: str, not_above_zero: str) -> float:
    """float(text) if it is finite and > 0; else ArgumentTypeError with the given words."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{not_a_number}, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{not_above_zero}, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite number > 0."""
    return _finite_above_zero(text, "expected a number", "must be > 0")


def seconds(text: str) -> float:
    """A finite time > 0 s."""
    return _finite_above_zero(text, "must be a time in s", "must be a finite time > 0 s")


def count(text: str) -> int:
    """A whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value
