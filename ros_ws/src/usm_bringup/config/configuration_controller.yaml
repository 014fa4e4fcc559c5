configuration_controller:
  ros__parameters:
    curve_factor: 0.3
    enabled: true
    front_length: 0.0
    k_ik: 0.5
    max_joint_acceleration: 0.0
    rear_length: 0.0
    status_period: 0.5
