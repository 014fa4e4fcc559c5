thrust_allocation:
  ros__parameters:
    damping: 0.01
    lockstep: true
    method: box
    status_period: 0.5
