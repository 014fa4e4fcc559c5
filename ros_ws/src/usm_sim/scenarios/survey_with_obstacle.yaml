# Path following among obstacles (issue 13): a survey line along +x at 5 m depth with an
# unmapped-in-the-path vertical cylinder of 1 m diameter standing on it, 0.15 m to the
# left of the line. The runner puts the CA planner between the guidance and the dynamic
# controller as the whole-body filter (usm_bringup.run_scenario.graph_of): the
# clearance of every link sits above the WLOS base-velocity and configuration tasks.
name: survey_with_obstacle
description: A 30 m survey line with a cylinder standing on it; whole-body avoidance while following the path.
mode: path_following
duration: 120.0
initial:
  position: [0.0, 0.0, -5.0]
  rpy: [0.0, 0.0, 0.0]
  joints: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
path:
  waypoints:
    - [0.0, 0.0, -5.0]
    - [30.0, 0.0, -5.0]
  speed: 0.5
obstacles:
  - {type: cylinder, position: [10.0, 0.15, -5.0], radius: 0.5, length: 6.0}
stop:
  path_complete: true
