wlos_guidance:
  ros__parameters:
    acceptance_radius: 0.0
    attitude_gain: 1.0
    end_behaviour: hold
    hold_gain: 0.3
    integral_gain: 0.0
    look_ahead: 3.0
    max_angular_acceleration: 0.0
    max_rate: 0.5
    status_period: 0.5
    surge_speed: 0.5
    wait_for_path: false
