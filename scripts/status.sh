#!/usr/bin/env bash
# Watch /usm/status of a running graph, one line per status:
#   scripts/status.sh [NODE ...] [--count N] [--timeout S]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh" >/dev/null
source "$root/scripts/_ros_env.sh"
exec "$root/.venv/bin/usm_status" "$@"
