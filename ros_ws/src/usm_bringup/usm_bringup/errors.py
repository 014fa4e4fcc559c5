"""The one exception of the bringup tools: why a run cannot go on, and its exit code."""
from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TypeVar

Args = TypeVar("Args")


class RunError(Exception):
    """The run cannot go on; ``code`` is the exit code (2: bad input, 1: a failure)."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


def exit_code(run: Callable[[Args], int], args: Args, prog: str) -> int:
    """``run(args)``'s exit code; a RunError is printed as ``prog: error: ...``."""
    try:
        return run(args)
    except RunError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
        return exc.code
