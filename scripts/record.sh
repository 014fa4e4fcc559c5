#!/usr/bin/env bash
# Record the graph's topics to a rosbag2 MCAP bag until Ctrl-C:
#   scripts/record.sh BAG_DIR [TOPIC_OR_PATTERN ...] [--ros-args ...]
# Without topics it records /usm/*, /clock and /robot_description.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
source "$root/scripts/_ros_env.sh"
if [[ $# -lt 1 || "$1" == -* ]]; then
  echo "usage: scripts/record.sh BAG_DIR [TOPIC_OR_PATTERN ...] [--ros-args ...]" >&2
  exit 2
fi
out="$1"; shift
topics=()
while [[ $# -gt 0 && "$1" != "--ros-args" ]]; do topics+=("$1"); shift; done
args=(--ros-args -p "output:=$out")
if [[ ${#topics[@]} -gt 0 ]]; then
  list="$(IFS=,; echo "${topics[*]}")"
  args+=(-p "topics:=[$list]")
fi
if [[ $# -gt 0 ]]; then shift; args+=("$@"); fi
exec "$root/.venv/bin/usm_recorder" "${args[@]}"
