"""Rate limiting of a reference: the one rule the guidance's and the controllers' ramps use.

    x_k = clip(x_k^desired, x_{k-1} - a dt, x_{k-1} + a dt)   per component,

so the reference changes no faster than ``a`` per second (a step becomes a ramp).
``a <= 0`` means no limit. Pure numpy, no rclpy.
"""
from __future__ import annotations

import numpy as np


def rate_limited(desired: np.ndarray, previous: np.ndarray, max_rate: float,
                 dt: float) -> np.ndarray:
    """``desired`` moved at most ``max_rate * dt`` away from ``previous`` (module docstring)."""
    desired = np.asarray(desired, dtype=float)
    if max_rate <= 0.0:
        return desired
    step = max_rate * max(dt, 0.0)
    return np.clip(desired, previous - step, previous + step)
