"""Matching inputs by time stamp, for nodes in the simulator's lockstep.

In lockstep (docs/architecture.md, "One lockstep tick") the simulator
publishes the state stamped t_k and waits for commands stamped t_k. A node
with several inputs (e.g. the dynamic controller: ``cmd_vel`` and ``odom``)
must compute from inputs that carry the same stamp, and must stamp its output
with it.

:class:`StampMatcher` keeps the last few messages of each input by stamp and
returns a complete set as soon as one exists for a stamp newer than the last
one used. With ``exact=False`` (real-time mode) it instead pairs the newest
message of the trigger input with the newest of the others.

:class:`AnswerCache` keeps a node's answer to the stamp it computed last. At
start-up the simulator re-publishes the t_0 state until every command arrived,
and a first answer can be lost before a subscriber matched: a node computes
each stamp once (integrators are never fed twice) and answers a repeat of it
with the same messages.
"""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from typing import Any, Protocol


class _Publisher(Protocol):
    def publish(self, msg: Any) -> None: ...


class AnswerCache:
    """The messages a node sent as its answer to ``stamp`` (ns), to send again."""

    def __init__(self) -> None:
        self.stamp: int | None = None
        self._sent: tuple[tuple[_Publisher, Any], ...] = ()

    def send(self, stamp: int, outputs: Iterable[tuple[_Publisher, Any] | None]) -> None:
        """Publish the ``(publisher, message)`` pairs (None: nothing) as the answer to ``stamp``."""
        self.stamp = stamp
        self._sent = tuple(o for o in outputs if o is not None)
        self._publish()

    def resend(self, stamp: int) -> bool:
        """Publish the answer again if ``stamp`` is the stamp answered last; whether it was."""
        if self.stamp is None or stamp != self.stamp:
            return False
        self._publish()
        return True

    def _publish(self) -> None:
        for publisher, msg in self._sent:
            publisher.publish(msg)


class StampMatcher:
    """Collect messages of several named inputs; release them in stamp-matched sets.

    ``exact=True`` (lockstep): a set is released as soon as every input has a
    message with the same stamp, whichever input completes it, regardless of
    arrival order. ``exact=False`` (real time): a set is released whenever
    the ``trigger`` input arrives and every other input has some message; the
    set's stamp is the trigger's. In both modes a stamp is released at most
    once and never one older than (or equal to) the last released stamp.
    """

    def __init__(self, inputs: list[str], trigger: str, exact: bool = True, depth: int = 20) -> None:
        if not inputs or len(set(inputs)) != len(inputs):
            raise ValueError(f"inputs must be distinct names, got {inputs}")
        if trigger not in inputs:
            raise ValueError(f"trigger {trigger!r} is not one of {inputs}")
        if depth < 1:
            raise ValueError(f"depth must be >= 1, got {depth}")
        self.inputs, self.trigger, self.exact, self.depth = list(inputs), trigger, exact, depth
        self._buffers: dict[str, OrderedDict[int, Any]] = {name: OrderedDict() for name in inputs}
        self.last_stamp: int | None = None

    def add(self, name: str, stamp_ns: int, msg: Any) -> tuple[int, dict[str, Any]] | None:
        """Store ``msg``; return ``(stamp, {input: msg})`` when a set is complete.

        In exact mode a message for a stamp at or before the last released
        one is dropped (so integrators are not fed twice and time never runs
        backwards); in latest mode that holds for the trigger, while the other
        inputs always keep their newest message. Each input keeps its
        ``depth`` most recent stamps.
        """
        if name not in self._buffers:
            raise ValueError(f"unknown input {name!r}; inputs: {self.inputs}")
        stale = self.last_stamp is not None and stamp_ns <= self.last_stamp
        if stale and (self.exact or name == self.trigger):
            return None
        buffer = self._buffers[name]
        buffer[stamp_ns] = msg
        buffer.move_to_end(stamp_ns)
        while len(buffer) > self.depth:
            buffer.popitem(last=False)
        if self.exact:
            return self._release_exact(stamp_ns)
        return self._release_latest(name)

    def reset(self) -> None:
        """Forget every message and the last released stamp (e.g. when the
        simulation clock restarts)."""
        for buffer in self._buffers.values():
            buffer.clear()
        self.last_stamp = None

    def _release(self, stamp_ns: int, picked: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        self.last_stamp = stamp_ns
        if self.exact:     # stamps at or before this one can never be released
            for buffer in self._buffers.values():
                for old in [s for s in buffer if s <= stamp_ns]:
                    del buffer[old]
        return stamp_ns, picked

    def _release_exact(self, stamp_ns: int) -> tuple[int, dict[str, Any]] | None:
        if not all(stamp_ns in self._buffers[n] for n in self.inputs):
            return None
        return self._release(stamp_ns, {n: self._buffers[n][stamp_ns] for n in self.inputs})

    def _release_latest(self, name: str) -> tuple[int, dict[str, Any]] | None:
        if name != self.trigger or not all(self._buffers[n] for n in self.inputs):
            return None
        stamp_ns = next(reversed(self._buffers[self.trigger]))
        return self._release(stamp_ns, {n: self._buffers[n][next(reversed(self._buffers[n]))]
                                        for n in self.inputs})
