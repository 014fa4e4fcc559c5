# The live graph's default world (scripts/graph.sh): no obstacles, no current,
# the robot straight at 5 m depth. Its path is what scripts/run_scenario.sh
# follows; scripts/graph.sh does not send it and waits for yours.
name: open_water
description: Empty world, the robot straight at -5 m depth; a 10 m path along +x.
mode: path_following
duration: 60.0
initial:
  position: [0.0, 0.0, -5.0]
  rpy: [0.0, 0.0, 0.0]
path:
  waypoints:
    - [0.0, 0.0, -5.0]
    - [10.0, 0.0, -5.0]
  speed: 0.3
