#!/usr/bin/env bash
# Run a scenario end to end into a fresh folder runs/<timestamp>-<scenario>/ and
# print where the bag, metrics and plots are:  scripts/demo.sh [SCENARIO] [run_scenario options]
# The default scenario is waypoint_navigation (thesis section 5.3.2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,4p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
scenario="waypoint_navigation"
if [[ $# -gt 0 && "$1" != -* ]]; then scenario="$1"; shift; fi
out="$root/runs/$(date +%Y%m%d-%H%M%S)-$(basename -- "$scenario" .yaml)"
"$root/.venv/bin/usm_run_scenario" "$scenario" --out "$out" "$@"
echo
echo "demo.sh: bag:     $out/bag"
echo "demo.sh: metrics: $out/metrics.json"
echo "demo.sh: plots:   $out/plots/"
echo "demo.sh: logs:    $out/*.log"
