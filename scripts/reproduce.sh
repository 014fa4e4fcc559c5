#!/usr/bin/env bash
# Reproduce Table 5.2 of the thesis: run `waypoint_navigation` with the
# configuration controller (CC) disabled and enabled, and print the integrated
# path deviation and thruster actuation of both runs, their ratio, and the
# steady-state path error after the last turn. This is done for each gain set:
# `table_5_1`, the dynamic controller's gains exactly as Table 5.1 prints them
# (K_P = diag(0.5, 0.5, 0.5, 0.13, 0.12, 0.12), K_D read as K_I =
# diag(0, 0, 0, 0.13, 0.13, 0.13)), and `tuned`, the scenario's own.
#
#   scripts/reproduce.sh [--out DIR] [--gains tuned|table_5_1|both] [--scenario NAME_OR_FILE]
#                        [--set NODE.PARAM=V ...] [--render]
#
# DIR defaults to runs/reproduce/<timestamp>; each run goes to DIR/<gains>/cc_disabled
# and DIR/<gains>/cc_enabled (bag, metrics.json, plots/). Extra --set overrides apply
# to every run. Each table is also written to DIR/<gains>/table.md. --render also writes
# each run's video (RUN/video.mp4, 8x real time, usm_render).
#
#   scripts/reproduce.sh --currents [--out DIR] [--set NODE.PARAM=V ...] [--render]
#
# instead runs straight_line_current and waypoint_navigation_current (thesis 6.2:
# ocean currents) with plain LOS and with integral LOS (integral_gain 0.25, the
# dynamic controller leaving sway to the current: kp, ki of v zero) and prints
# path deviation, thrust, steady-state error and crab angle side by side
# (DIR/currents/<scenario>/<los|ilos>, table in DIR/currents/table.md).
#
# This is `usm_reproduce path_following` (usm_bringup/reproduce.py).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
exec "$root/.venv/bin/usm_reproduce" path_following "$@"
