"""The one exception of the bringup tools: why a run cannot go on, and its exit code."""
from __future__ import annotations


class RunError(Exception):
    """The run cannot go on; ``code`` is the exit code (2: bad input, 1: a failure)."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code
