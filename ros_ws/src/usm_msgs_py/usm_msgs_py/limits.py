"""What is physical for this robot and world: the bounds every input number is checked against.

The scenario loader, the guidance's path and goal validators and the
obstacle-marker reader refuse a finite number beyond these, naming the field
and the bound: a waypoint at x = 1e300 overflows the guidance, an initial
position of 1e200 diverges the physics at the first step.

The bounds are generous for the USM (about 1.5 m long, cruising at 0.2-0.5 m/s)
and tight enough that squares and products of them stay far from overflow.
"""
from __future__ import annotations

import math

MAX_COORDINATE = 1.0e4       # m, |x|, |y|, |z| of a world position: a 10 km work area
MAX_SPEED = 5.0              # m/s, path speed and water current (tidal streams peak near 5 m/s)
MAX_OBSTACLE_SIZE = 1.0e3    # m, an obstacle's radius, length or box edge
MAX_ANGLE = 2.0 * math.pi    # rad, |roll|, |pitch|, |yaw| and |joint angle| as written
MAX_DURATION = 1.0e5         # s of simulated time in one run (about 28 h)
MAX_ANGULAR_RATE = 10.0      # rad/s, a base or joint rate reference (the USM turns at < 1 rad/s)
MAX_FORCE = 1.0e4            # N or N m, a thrust, wrench force or torque command


def out_of_bound(value: float, bound: float, unit: str) -> str | None:
    """Why ``|value|`` exceeds ``bound`` (``"outside +-1e+04 m, got 1e+300"``), or None."""
    if abs(value) <= bound:
        return None
    return f"outside +-{bound:g} {unit}, got {value:g}".rstrip()
