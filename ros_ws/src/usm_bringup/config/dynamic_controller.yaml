dynamic_controller:
  ros__parameters:
    accel_limit:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    added_mass: true
    integral_limit:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    joint_reaction_feedforward: false
    ki:
    - 1.5
    - 1.5
    - 1.5
    - 0.6
    - 0.6
    - 0.6
    kp:
    - 2.0
    - 2.0
    - 2.0
    - 1.0
    - 1.0
    - 1.0
    lockstep: true
    max_dt: 1.0
    reference_feedforward: true
    status_period: 0.5
