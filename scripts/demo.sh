#!/usr/bin/env bash
# Run a scenario end to end into a fresh folder runs/<timestamp>-<scenario>/ and
# print where the bag, metrics, plots and video are:
#   scripts/demo.sh [SCENARIO] [--no-video] [run_scenario options]
# The default scenario is waypoint_navigation (thesis section 5.3.2). The video
# (video.mp4, 8x real time) is rendered from the bag afterwards; --no-video skips it.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
scenario="waypoint_navigation"
if [[ $# -gt 0 && "$1" != -* ]]; then scenario="$1"; shift; fi
video=1
args=()
for arg in "$@"; do
  if [[ "$arg" == "--no-video" ]]; then video=0; else args+=("$arg"); fi
done
out="$root/runs/$(date +%Y%m%d-%H%M%S)-$(basename -- "$scenario" .yaml)"
"$root/.venv/bin/usm_run_scenario" "$scenario" --out "$out" ${args[@]+"${args[@]}"}
if [[ $video == 1 ]]; then
  "$root/scripts/render.sh" "$out" --out "$out/video.mp4" --speed 8
fi
echo
echo "demo.sh: bag:     $out/bag"
echo "demo.sh: metrics: $out/metrics.json"
echo "demo.sh: plots:   $out/plots/"
[[ $video == 1 ]] && echo "demo.sh: video:   $out/video.mp4"
echo "demo.sh: logs:    $out/*.log"
