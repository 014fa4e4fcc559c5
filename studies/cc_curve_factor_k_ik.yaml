# The configuration controller's trade-off on the thesis's waypoint path (section 5.3):
# curve factor c_f (eq. 4.9: how much the body bends into the LOS direction) against
# K_IK (the IK gain of the joint references). Table 5.1's choice is c_f = 0.3, K_IK = 0.5,
# the middle point. The Pareto front of path deviation against thruster actuation shows
# whether it is on the front (scripts/sweep.sh --study studies/cc_curve_factor_k_ik.yaml).
description: curve_factor x k_ik of the configuration controller on waypoint_navigation
scenario: waypoint_navigation
grid:
  configuration_controller.curve_factor: [0.1, 0.3, 0.6]
  configuration_controller.k_ik: [0.25, 0.5, 1.0]
repeat: 1
