"""Validation of the simulator's command inputs, without ROS.

Thrust commands (``/usm/thrust_cmd``: name = thruster, effort = N) and joint
commands (``/usm/joint_cmd``: name = joint, position = rad, optional velocity
= rad/s) may name any subset of the thrusters or joints, each at most once;
entries not named keep their previous value. A command is rejected as a
whole, and never applied, when a name is unknown or repeated, when a value
array does not have one entry per name, or when a value is NaN, infinite or
beyond its bound (:mod:`usm_msgs_py.limits`: thrust ``MAX_FORCE``, joint
angle ``MAX_ANGLE``, joint rate ``MAX_ANGULAR_RATE``).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from usm_msgs_py.limits import MAX_ANGLE, MAX_ANGULAR_RATE, MAX_FORCE


class CommandError(ValueError):
    """A command that must not be applied; the message says why."""


def _indices(names: Sequence[str], known: dict[str, int], what: str) -> np.ndarray:
    if not names:
        raise CommandError(f"{what}: no names")
    if len(set(names)) != len(names):
        raise CommandError(f"{what}: repeated names in {list(names)}")
    unknown = [n for n in names if n not in known]
    if unknown:
        raise CommandError(f"{what}: unknown names {unknown} (known: {list(known)})")
    return np.array([known[n] for n in names], dtype=int)


def _values(values: Sequence[float], n: int, what: str, field: str, bound: float,
            unit: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (n,):
        raise CommandError(f"{what}: {n} names but {arr.size} {field} values")
    if not np.all(np.isfinite(arr)):
        raise CommandError(f"{what}: non-finite {field} {arr.tolist()}")
    if np.any(np.abs(arr) > bound):
        raise CommandError(f"{what}: {field} outside +-{bound:g} {unit}: {arr.tolist()}")
    return arr


class CommandMerger:
    """Apply validated partial commands to a full vector in canonical order."""

    def __init__(self, names: Sequence[str], what: str) -> None:
        self.names = list(names)
        self.what = what
        self._index = {n: i for i, n in enumerate(self.names)}

    def thrust(self, current: np.ndarray, names: Sequence[str],
               effort: Sequence[float]) -> np.ndarray:
        """New thrust vector, N, from a JointState's (name, effort)."""
        idx = _indices(names, self._index, self.what)
        values = _values(effort, len(idx), self.what, "effort", MAX_FORCE, "N")
        out = np.array(current, dtype=float)
        out[idx] = values
        return out

    def joints(self, q: np.ndarray, qdot: np.ndarray, names: Sequence[str],
               position: Sequence[float], velocity: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """New (position, velocity) references from a JointState; velocity may be empty (= 0)."""
        idx = _indices(names, self._index, self.what)
        pos = _values(position, len(idx), self.what, "position", MAX_ANGLE, "rad")
        vel = (np.zeros(len(idx)) if len(velocity) == 0
               else _values(velocity, len(idx), self.what, "velocity", MAX_ANGULAR_RATE, "rad/s"))
        q_out, qd_out = np.array(q, dtype=float), np.array(qdot, dtype=float)
        q_out[idx], qd_out[idx] = pos, vel
        return q_out, qd_out
