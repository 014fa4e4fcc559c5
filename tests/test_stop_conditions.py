"""usm_bringup.stop_conditions: the earliest tick that met a stop condition stops the run."""
from __future__ import annotations

import dataclasses

from usm_bringup.stop_conditions import first_stop
from usm_sim.scenarios import open_scenario

S = 1_000_000_000


def test_duration_stops_at_the_duration_not_at_the_watchers_time():
    scenario = open_scenario("straight_line")
    duration = int(round(scenario.duration * S))
    assert first_stop(scenario, duration - S // 20, None, None) is None
    stamp, why = first_stop(scenario, duration + 3 * S, None, None)
    assert stamp == duration and why == f"duration {scenario.duration:g} s reached"


def test_path_complete_counts_only_when_the_scenario_asks_for_it():
    scenario = open_scenario("waypoint_navigation")
    assert scenario.stop.path_complete
    assert first_stop(scenario, 200 * S, None, 150 * S) == (150 * S, "path complete at t = 150.00 s")
    ignoring = dataclasses.replace(scenario, stop=dataclasses.replace(scenario.stop,
                                                                       path_complete=False))
    assert first_stop(ignoring, 200 * S, None, 150 * S) is None


def test_the_earliest_condition_wins():
    scenario = open_scenario("cluttered")
    tol = scenario.stop.goal_tolerance
    stamp, why = first_stop(scenario, 60 * S, (40 * S, 0.15), None)
    assert stamp == 40 * S
    assert why == f"end-effector within {tol:g} m of the goal (0.150 m) at t = 40.00 s"
    late = int(round(scenario.duration * S)) + S
    assert first_stop(scenario, late + S, (late, 0.1), None)[0] == int(round(scenario.duration * S))
