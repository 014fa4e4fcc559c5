usm_sim:
  ros__parameters:
    cob_height: 0.01
    control_period: 0.05
    duration: 0.0
    hydrodynamics: ''
    lockstep_timeout: 2.0
    mode: lockstep
    paused: false
    physics_timestep: 0.002
    real_time_factor: 1.0
    scenario: open_water
    status_period: 0.5
    thruster_time_constant: 0.0
    viewer: false
    watchdog_timeout: 0.5
