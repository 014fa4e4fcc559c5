# waypoint_navigation (thesis section 5.3.2) in a 0.2 m/s current at 45 degrees,
# for integral LOS against plain LOS (scripts/reproduce.sh --currents). The rest
# is the shipped waypoint_navigation scenario, whose comments follow.
# Waypoint navigation (thesis section 5.3.2, Figs. 5.2-5.5, Tables 5.1-5.2).
# The path tests every quality of the path-following controller:
#   - 3D: it descends 3 m between W1 and W2;
#   - long straight segments (W0-W1, 25 m; W5-W6, 30 m) to converge to a steady state;
#   - wide turns (W1: 28 deg, W2: 33 deg);
#   - narrow turns (W3: 75 deg, W4: 45 deg) and a change of direction (W5: 174 deg).
# The base starts 4 m to the side of and 2 m above the first segment, heading +x.
# scripts/reproduce.sh runs it with the configuration controller disabled and
# enabled (Table 5.2); the steady-state error is measured on the last segment.
name: waypoint_navigation_current
description: The waypoint_navigation path in a 0.2 m/s current at 45 degrees (along +x+y).
mode: path_following
duration: 360.0
current: [0.1414213562373095, 0.1414213562373095, 0.0]
initial:
  position: [0.0, 4.0, -8.0]
  rpy: [0.0, 0.0, 0.0]
path:
  speed: 0.5
  waypoints:
    - [-5.0, 0.0, -10.0]
    - [20.0, 0.0, -10.0]
    - [35.0, 8.0, -13.0]
    - [43.0, 22.0, -13.0]
    - [35.0, 30.0, -13.0]
    - [7.0, 30.0, -13.0]
    - [37.0, 33.0, -13.0]
params:
  # Table 5.1's look-ahead for the guidance. The dynamic
  # controller's gains are retuned (docs/path_following.md, "Results: Table 5.2"): Table 5.1's
  # K_P = (0.5, 0.5, 0.5, 0.13, 0.12, 0.12) with no integral on the linear axes
  # leaves the surge at half the reference against the drag, and its rotational
  # gains do not get the base round the 174-degree turn.
  # wait_for_path: the simulator holds t_0 until the guidance has the path (deterministic start)
  wlos_guidance: {look_ahead: 3.0, wait_for_path: true}
  # The configuration controller bends more gently than Table 5.1's (c_f 0.3, K_IK 0.5)
  # and its joint-rate references change by at most 0.2 rad/s^2: in the current, Table
  # 5.1's bend with that limit still chattered (4 saturation reversals in the 174-degree
  # turn); this one does not, on two thirds of the thrust (docs/path_following.md, "Smooth control").
  configuration_controller: {curve_factor: 0.1, k_ik: 0.25, max_joint_acceleration: 0.2}
  dynamic_controller:
    kp: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    ki: [1.5, 1.5, 1.5, 0.6, 0.6, 0.6]
stop:
  path_complete: true
