#!/usr/bin/env bash
# Start the MuJoCo simulator alone (node usm_sim):
#   scripts/sim.sh [SCENARIO] [--realtime] [--viewer] [--ros-args ...]
# SCENARIO is a YAML path or a shipped scenario name (default: straight_line).
# Lockstep (the default) waits for commands only on command topics that have
# publishers, so alone it runs as fast as it can; --realtime paces it on the
# wall clock (real_time_factor 1). Extra ROS arguments follow --ros-args, e.g.
#   scripts/sim.sh cluttered --realtime --ros-args -p real_time_factor:=2.0
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh" >/dev/null
scenario="straight_line"
params=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --realtime) params+=(-p mode:=realtime); shift ;;
    --viewer) params+=(-p viewer:=true); shift ;;
    --ros-args) break ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    -*) echo "sim.sh: unknown option $1" >&2; exit 2 ;;
    *) scenario="$1"; shift ;;
  esac
done
source "$root/scripts/_ros_env.sh"
exec "$root/.venv/bin/usm_sim" --ros-args -p "scenario:=$scenario" "${params[@]}" "$@"
