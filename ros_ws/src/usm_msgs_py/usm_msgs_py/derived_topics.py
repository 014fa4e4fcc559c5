"""Topics the recorder derives from the recorded ones and writes to the bag itself.

Some messages a viewer needs cannot be published here: ``tf2_msgs`` has no Python
wheel, so no node can publish ``/tf``, but the rosbags type store knows the type
and the bag writer can store it. A *deriver* reads recorded messages (the CDR
bytes as received) and returns messages to write beside them, stamped like their
inputs. Packages plug derivers in through the entry-point group
``usm_recorder.derived`` (as pluginlib does for C++ nodes): ``usm_motion_control``
registers ``tf`` (``/tf`` and ``/usm/thrust_markers``, from the kinematics), so
this package needs no import of the packages above it.
"""
from __future__ import annotations

from importlib.metadata import entry_points
from typing import Protocol

GROUP = "usm_recorder.derived"


class Deriver(Protocol):
    """Reads some recorded topics, writes others."""

    inputs: tuple[str, ...]             # topics it reads
    outputs: dict[str, str]             # topic it writes -> message type ("pkg/msg/Type")

    def feed(self, topic: str, data: bytes) -> list[tuple[str, bytes]]:
        """The CDR bytes of one recorded message of an input topic -> (topic, CDR bytes)
        of the messages to write now (often none)."""
        ...


def available() -> dict[str, object]:
    """Name -> entry point of every installed deriver."""
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def load(names: list[str]) -> dict[str, Deriver]:
    """The derivers called ``names``, constructed; KeyError names an unknown one."""
    found = available()
    unknown = [n for n in names if n not in found]
    if unknown:
        raise KeyError(f"no recorder deriver {unknown} (installed: {sorted(found)})")
    return {name: found[name].load()() for name in names}
