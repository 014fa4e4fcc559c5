#!/usr/bin/env bash
# Publish a path to a running graph: scripts/send_path.sh FILE.yaml | x,y,z x,y,z ... [--speed V]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
source "$root/scripts/_ros_env.sh"
exec "$root/.venv/bin/usm_send_path" "$@"
