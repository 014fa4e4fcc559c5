#!/usr/bin/env bash
# Bring up the live graph: the simulator in realtime and every controller of MODE,
# waiting for paths (scripts/send_path.sh) or goals (scripts/send_goal.sh):
#   scripts/graph.sh path_following|collision_avoidance [--scenario S] [--record BAG_DIR]
#                    [--set NODE.PARAM=VALUE ...] [--respawn]
# Ctrl-C stops it. See usm_bringup/live_graph.py and docs/running.md, "The live graph".
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh" >/dev/null
source "$root/scripts/_ros_env.sh"
exec "$root/.venv/bin/usm_graph" "$@"
