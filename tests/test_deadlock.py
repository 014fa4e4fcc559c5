"""Deadlock detection and the detour roadmap (usm_guidance.deadlock).

* The monitor fires after a full window of constrained ticks without progress,
  not before, not while progress is made and not when unconstrained.
* In the shipped ``trap`` (a U open towards the robot) the detour from the back
  of the U reaches the goal through free space, every segment clear, the same
  every time; a goal sealed in a closed box has none.
"""
from __future__ import annotations

import numpy as np
import pytest

from usm_guidance.deadlock import DeadlockParams, ProgressMonitor, plan_detour
from usm_guidance.obstacle_distance import ObstacleSet
from usm_msgs_py.scenario import Obstacle, Primitive
from usm_sim.scenarios import open_scenario

PARAMS = DeadlockParams(window=10.0, min_progress=0.3)


def test_monitor_fires_after_a_window_without_progress():
    monitor = ProgressMonitor(PARAMS)
    fired = [monitor.update(0.1 * k, 5.0 - 0.001 * k, True) for k in range(101)]
    assert fired.index(True) == 100 and sum(fired) == 1


@pytest.mark.parametrize("distance, constrained", [
    (lambda k: 5.0 - 0.01 * k, True),          # 1 m in 10 s: progress
    (lambda k: 5.0, False),                     # no clearance task active
])
def test_monitor_stays_quiet(distance, constrained):
    monitor = ProgressMonitor(PARAMS)
    assert not any(monitor.update(0.1 * k, distance(k), constrained) for k in range(300))


def test_an_unconstrained_tick_starts_the_window_again():
    monitor = ProgressMonitor(PARAMS)
    for k in range(90):
        assert not monitor.update(0.1 * k, 5.0, True)
    assert not monitor.update(9.0, 5.0, False)
    assert not any(monitor.update(9.1 + 0.1 * k, 5.0, True) for k in range(90))


def test_detour_out_of_the_trap():
    scenario = open_scenario("trap")
    obstacles = ObstacleSet(scenario.obstacles)
    stuck, goal = np.array([6.55, 0.0, -5.0]), np.array(scenario.goal)
    path = plan_detour(obstacles, stuck, goal, DeadlockParams())
    assert path is not None and np.allclose(path[-1], goal)
    legs = np.array([stuck, *path])
    clear = [obstacles.capsule_distance(a, b, 0.0) for a, b in zip(legs[:-1], legs[1:])]
    assert min(clear) > 0.0                     # every leg in free water
    assert min(clear[1:]) >= DeadlockParams().clearance - 1e-9
    again = plan_detour(obstacles, stuck, goal, DeadlockParams())
    assert all(np.array_equal(a, b) for a, b in zip(path, again))


def test_no_detour_into_a_sealed_box():
    walls = [Primitive("box", c, size=s) for c, s in [
        ((0.0, 0.0, 2.0), (4.0, 4.0, 0.4)), ((0.0, 0.0, -2.0), (4.0, 4.0, 0.4)),
        ((2.0, 0.0, 0.0), (0.4, 4.0, 4.0)), ((-2.0, 0.0, 0.0), (0.4, 4.0, 4.0)),
        ((0.0, 2.0, 0.0), (4.0, 0.4, 4.0)), ((0.0, -2.0, 0.0), (4.0, 0.4, 4.0))]]
    obstacles = ObstacleSet([Obstacle(parts=tuple(walls))])
    assert plan_detour(obstacles, np.array([8.0, 0.0, 0.0]), np.zeros(3), DeadlockParams()) is None
