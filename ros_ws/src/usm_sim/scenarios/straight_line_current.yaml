# straight_line in a 0.3 m/s cross current (thesis section 6.2: path following
# "is not designed to handle any form of external disturbances like ocean
# currents"). An 80 m line along +x at 5 m depth; the current flows along +y.
# With plain LOS the dynamic controller's velocity integral holds the path by
# pushing sideways with the tunnel thrusters; with integral LOS (Caharija et al.
# 2016) the base heads into the current instead. scripts/reproduce.sh --currents
# runs both (ILOS with the sway axis left to the current: kp/ki of v zero).
name: straight_line_current
description: 80 m straight path along +x at -5 m depth in a 0.3 m/s cross current along +y.
mode: path_following
duration: 240.0
current: [0.0, 0.3, 0.0]
initial:
  position: [0.0, 0.0, -5.0]
  rpy: [0.0, 0.0, 0.0]
path:
  waypoints:
    - [0.0, 0.0, -5.0]
    - [80.0, 0.0, -5.0]
  speed: 0.5
params:
  wlos_guidance: {look_ahead: 3.0}
  dynamic_controller:
    kp: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
    ki: [1.5, 1.5, 1.5, 0.6, 0.6, 0.6]
stop:
  path_complete: true
