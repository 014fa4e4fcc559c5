"""How often a lockstep node publishes its ``/usm/status``.

A status on every control tick was a third of the graph's messages
(docs/benchmarks.md, "Speed of the lockstep graph"), and nothing reads most
of them. :class:`StatusRate` lets a status through when

* its stamp is the first one, or at least ``period_ns`` after the last one let
  through (the first answer at t_0 always carries a status: the runner's
  start-up gate waits for one from every node);
* its level or message changed since the last one let through;
* one of its ``events`` values changed: the keys a reader must see on the
  very tick they change (WLOS ``path_complete``, the runner's stop rule; the
  CA planner's ``active_tasks``, whose spans the analysis measures).

With ``period_ns = 0`` every status goes through. No rclpy here.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any


class StatusRate:
    def __init__(self, period_ns: int, events: Iterable[str] = ()) -> None:
        if period_ns < 0:
            raise ValueError(f"status period must be >= 0 ns, got {period_ns}")
        self.period_ns = int(period_ns)
        self.events = tuple(events)
        self._last: tuple[int, Any] | None = None       # (stamp, what changes it)

    def due(self, stamp: int, level: Any, message: str, values: Mapping[str, str]) -> bool:
        """Whether the status stamped ``stamp`` is published; if so it is remembered."""
        key = (level, message, tuple(values.get(k) for k in self.events))
        last = self._last
        if (self.period_ns and last is not None and key == last[1]
                and 0 <= stamp - last[0] < self.period_ns):
            return False
        self._last = (stamp, key)
        return True
