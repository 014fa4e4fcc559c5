"""When a run stops: the scenario's stop conditions, judged on stamps (pure).

The earliest tick that met a condition wins, so the stop does not depend on
how far the watcher lags behind the simulator:

* the duration (simulated s) is reached;
* ``stop.goal_tolerance``: the end-effector is within this distance of the goal
  (the stamp of the odometry and joint states the distance came from);
* ``stop.path_complete``: WLOS reports ``path_complete = true`` (its status's stamp).
"""
from __future__ import annotations

from usm_msgs_py.scenario import Scenario


def first_stop(scenario: Scenario, sim_ns: int, goal_reached: tuple[int, float] | None,
               path_complete_ns: int | None) -> tuple[int, str] | None:
    """(stamp in ns, why) of the earliest met condition at simulated time ``sim_ns``,
    or None. ``goal_reached`` is (stamp, distance) of the first tick within tolerance."""
    duration_ns = int(round(scenario.duration * 1e9))
    met: list[tuple[int, str]] = []
    if goal_reached is not None:
        stamp, distance = goal_reached
        met.append((stamp, f"end-effector within {scenario.stop.goal_tolerance:g} m of "
                           f"the goal ({distance:.3f} m) at t = {stamp / 1e9:.2f} s"))
    if scenario.stop.path_complete and path_complete_ns is not None:
        met.append((path_complete_ns, f"path complete at t = {path_complete_ns / 1e9:.2f} s"))
    if sim_ns >= duration_ns:
        met.append((duration_ns, f"duration {scenario.duration:g} s reached"))
    return min(met) if met else None
