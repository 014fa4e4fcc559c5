# Waypoint navigation (thesis section 5.3.2, Figs. 5.2-5.5, Tables 5.1-5.2).
# The path tests every quality of the path-following controller:
#   - 3D: it descends 3 m between W1 and W2;
#   - long straight segments (W0-W1, 25 m; W5-W6, 30 m) to converge to a steady state;
#   - wide turns (W1: 28 deg, W2: 33 deg);
#   - narrow turns (W3: 75 deg, W4: 45 deg) and a change of direction (W5: 174 deg).
# The base starts 4 m to the side of and 2 m above the first segment, heading +x.
# scripts/reproduce.sh runs it with the configuration controller disabled and
# enabled (Table 5.2); the steady-state error is measured on the last segment.
name: waypoint_navigation
description: 3D waypoint path with long straight segments, wide turns, narrow turns and a 174-degree change of direction (thesis section 5.3.2).
mode: path_following
duration: 300.0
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
  # Table 5.1 for the guidance (look-ahead, curve factor, K_IK). The dynamic
  # controller's gains are retuned (docs/path_following.md, "Results: Table 5.2"): Table 5.1's
  # K_P = (0.5, 0.5, 0.5, 0.13, 0.12, 0.12) with no integral on the linear axes
  # leaves the surge at half the reference against the drag, and its rotational
  # gains do not get the base round the 174-degree turn.
  # wait_for_path: the simulator holds t_0 until the guidance has the path (deterministic start)
  wlos_guidance: {look_ahead: 3.0, wait_for_path: true}
  # max_joint_acceleration (not in the thesis): the joint-rate references change by at
  # most 0.2 rad/s^2. Without it the CC swings the joints at up to 19 rad/s^2 in the two
  # tight turns and the thrusters chatter between their limits (docs/path_following.md, "Smooth control").
  configuration_controller: {curve_factor: 0.3, k_ik: 0.5, max_joint_acceleration: 0.2}
  dynamic_controller:
    kp: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    ki: [1.5, 1.5, 1.5, 0.6, 0.6, 0.6]
stop:
  path_complete: true
