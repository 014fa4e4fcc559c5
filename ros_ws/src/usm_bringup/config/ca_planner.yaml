ca_planner:
  ros__parameters:
    ca_method: caps
    ca_per_part: false
    caps:
    - cap_head
    - cap_base
    - cap_tail
    d_min: 0.15
    deadlock_min_progress: 0.3
    deadlock_window: 15.0
    detour_clearance: 0.6
    follow_acceleration: 0.5
    follow_guidance: false
    goal_tolerance: 0.2
    influence: 1.5
    joint_margin: 0.05
    k_ca: 1.0
    k_clearance: 1.0
    k_dir: 1.0
    k_follow_joints: 2.0
    k_joint_limit: 2.0
    max_angular_speed: 0.5
    max_linear_speed: 0.4
    posture_gain: 0.2
    r_o: 1.0
    status_period: 0.5
    wait_for_goal: false
