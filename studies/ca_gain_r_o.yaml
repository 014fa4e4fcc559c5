# Safety margin against speed in collision avoidance (thesis section 5.4.2, Fig. 5.11):
# the CA task gain K_CA against the minimum desired distance R_o, on the scene of
# gain_low / gain_high (one upright cylinder beside the straight line to the goal).
# Plotted: the closest CAP distance against the time to the goal.
description: k_ca x r_o of the CA planner on the gain_low / gain_high scene
scenario: gain_low
grid:
  ca_planner.k_ca: [0.1, 0.5, 2.0]
  ca_planner.r_o: [1.0, 1.5, 2.0]
repeat: 1
