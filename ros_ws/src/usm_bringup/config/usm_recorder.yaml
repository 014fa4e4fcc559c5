usm_recorder:
  ros__parameters:
    chunk_size: 262144
    derived:
    - tf
    discovery_period: 0.5
    flush_period: 1.0
    output: ''
    status_period: 1.0
    topics:
    - /usm/*
    - /clock
    - /robot_description
