#!/usr/bin/env bash
# Reproduce the collision-avoidance results of thesis section 5.4 (Figs. 5.10-5.14):
# run the six shipped scenarios in lockstep and print, beside the thesis's numbers,
# per scenario: goal reached and the time, final end-effector distance to the goal,
# the minimum distance of each CAP to the obstacles, the whole-body minimum distance
# (link capsules) and the contacts counted by the simulator.
#
#   scripts/reproduce_ca.sh [--out DIR] [--only NAME[,NAME..]] [--set NODE.PARAM=V ...] [--render]
#
# DIR defaults to runs/reproduce_ca/<timestamp>; each run goes to DIR/<scenario>
# (bag, metrics.json, plots/ with ee_active.png and snapshots.png). The table is
# also written to DIR/table.md. --render also writes each run's video
# (DIR/<scenario>/video.mp4, 4x real time, side view, usm_render).
#
# This is `usm_reproduce collision_avoidance` (usm_bringup/reproduce.py).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
exec "$root/.venv/bin/usm_reproduce" collision_avoidance "$@"
