"""Checks of a scenario's geometry that need the obstacle distances, made before any
node starts: the end-effector goal and the robot's start must not be inside an
obstacle (the CA planner would refuse such a goal mid-start-up and hold the robot
still for the whole run; a body started inside an obstacle is thrown out by the
contact solver). Distances are those of :class:`.obstacle_distance.ObstacleSet`.
"""
from __future__ import annotations

from usm_guidance.obstacle_distance import ObstacleSet
from usm_msgs_py.scenario import Scenario, ScenarioError


def check_geometry(scenario: Scenario) -> None:
    """ScenarioError naming the field when the goal or the initial base position is
    inside an obstacle (or on its surface)."""
    if not scenario.obstacles:
        return
    obstacles = ObstacleSet(scenario.obstacles)
    points = [("initial.position", scenario.initial.position)]
    if scenario.goal is not None:
        points.append(("goal", scenario.goal))
    for where, point in points:
        closest = obstacles.closest(point)
        if closest.distance <= 0.0:
            raise ScenarioError(f"{scenario.source}: {where}: {list(point)} is inside "
                                f"obstacles[{closest.obstacle_index}] "
                                f"({-closest.distance:.3f} m deep)")
