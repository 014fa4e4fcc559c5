# Whole-body collision avoidance (issue 13): the "steel beams of subsea structure
# protection cages" of the thesis's introduction. A row of vertical beams of 0.3 m
# diameter, centres 0.9 m apart, so 0.6 m of water between neighbours, stands across
# the way to the goal; the gap on the line to the goal is off centre by 0.2 m. The
# USM (0.17 m across) must pass between two beams with its whole body. Beams reach
# 3 m above and below the start depth, so going round is far longer than going through.
name: cage
description: A row of vertical beams 0.6 m apart across the way; the robot must pass between two of them.
mode: collision_avoidance
duration: 120.0
initial:
  position: [0.0, 0.0, -5.0]
  rpy: [0.0, 0.0, 0.0]
  joints: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal: [10.0, 0.0, -5.0]
obstacles:
  - {type: cylinder, position: [5.0, -2.50, -5.0], radius: 0.15, length: 6.0}
  - {type: cylinder, position: [5.0, -1.60, -5.0], radius: 0.15, length: 6.0}
  - {type: cylinder, position: [5.0, -0.70, -5.0], radius: 0.15, length: 6.0}
  - {type: cylinder, position: [5.0, 0.20, -5.0], radius: 0.15, length: 6.0}
  - {type: cylinder, position: [5.0, 1.10, -5.0], radius: 0.15, length: 6.0}
  - {type: cylinder, position: [5.0, 2.00, -5.0], radius: 0.15, length: 6.0}
params:
  ca_planner:
    ca_method: whole_body
    k_dir: 1.0
    wait_for_goal: true       # deterministic start: the sim steps once the goal is in
stop:
  goal_tolerance: 0.2
