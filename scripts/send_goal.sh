#!/usr/bin/env bash
# Publish an end-effector goal to a running graph: scripts/send_goal.sh X Y Z
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
source "$root/scripts/_ros_env.sh"
exec "$root/.venv/bin/usm_send_goal" "$@"
