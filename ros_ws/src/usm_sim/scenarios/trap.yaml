# Deadlock (issue 13, thesis section 6.2): a U-shaped compound of three boxes, open
# towards the robot, stands between the start and the goal. The directional task pulls
# the end-effector into the U, and at its back wall no motion in the null space of the
# clearance tasks brings it closer to the goal: the planner must detect the deadlock and
# leave by a detour (usm_guidance.deadlock).
name: trap
description: A U-shaped obstacle open towards the robot between the start and the goal; escape from deadlock.
mode: collision_avoidance
duration: 300.0
initial:
  position: [0.0, 0.0, -5.0]
  rpy: [0.0, 0.0, 0.0]
  joints: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
goal: [12.0, 0.0, -5.0]
obstacles:
  - type: compound
    parts:
      - {type: box, position: [7.0, 0.0, -5.0], size: [0.4, 5.0, 4.0]}     # back wall
      - {type: box, position: [5.2, 2.3, -5.0], size: [3.6, 0.4, 4.0]}     # side walls
      - {type: box, position: [5.2, -2.3, -5.0], size: [3.6, 0.4, 4.0]}
params:
  ca_planner:
    ca_method: whole_body
    k_dir: 1.0
    wait_for_goal: true       # deterministic start: the sim steps once the goal is in
stop:
  goal_tolerance: 0.2
