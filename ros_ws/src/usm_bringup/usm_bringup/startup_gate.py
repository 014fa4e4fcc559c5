"""The start-up gate: has the recorder recorded a message of every publisher yet?

A DDS writer and reader match separately, and only a message received proves
both did. The simulator starts paused and re-publishes its t_0 state, every
node answers it, and the runner releases the simulator only once the
recorder's status shows a message of every started node's publishers
(``contract.PUBLISHED_BY``): so no node's first messages are lost to
discovery, however slow the machine.
"""
from __future__ import annotations

from dataclasses import dataclass

from usm_msgs_py.contract import ON_ACCEPTANCE, STATUS

from .graph import Graph


@dataclass(frozen=True)
class RecorderReport:
    """What the recorder's status says it has recorded (see usm_msgs_py.usm_recorder)."""
    messages: dict[str, int]            # recorded topic -> messages recorded
    status_from: frozenset[str]         # nodes whose /usm/status was recorded

    @classmethod
    def from_values(cls, values: dict[str, str]) -> RecorderReport:
        messages = {key.removeprefix("messages/"): int(value) for key, value in values.items()
                    if key.startswith("messages/") and value.isdigit()}
        names = values.get("status_from", "")
        return cls(messages, frozenset(names.split(",")) if names else frozenset())


def recorder_missing(report: RecorderReport | None, started: list[str] | tuple[str, ...],
                     latched: str, graph: Graph) -> list[str]:
    """What the recorder has not recorded yet of the ``started`` nodes' publishers
    (their rows of ``graph.published_by``, where recorded): on /usm/status a
    status naming each node, on every other topic (which has one started
    publisher: tested) a message, except ``contract.ON_ACCEPTANCE``; and the
    runner's own ``latched`` path or goal. Empty: all there."""
    if report is None:
        return ["the recorder's status"]
    missing = []
    rows = {name: graph.published_by(name) for name in started}
    published = {t for name in started for t in rows[name]} - set(ON_ACCEPTANCE)
    for topic in sorted(published | {latched}):
        if topic not in report.messages:
            continue                                    # not recorded
        if topic == STATUS:
            silent = [n for n in started if STATUS in rows[n]
                      and n not in report.status_from]
            missing += [f"a status of {n}" for n in silent]
        elif report.messages[topic] == 0:
            missing.append(f"a message on {topic}")
    return missing
