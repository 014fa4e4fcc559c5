#!/usr/bin/env bash
# Profile the lockstep graph: run waypoint_navigation (60 s simulated, every node a
# process, recorder on) and sample every process with py-spy for 10 s of wall time
# once the simulator is released; print a table of CPU per control tick per process,
# split into executor/rclpy, publishing (serialisation + DDS) and our own code.
#
#   benchmarks/profile_graph.sh [OUT_DIR] [run_scenario options, e.g. --composed]
#
# py-spy (a sampling profiler from PyPI) is installed into .venv on first use; it is a
# development tool, not a dependency of the stack. The raw samples stay in OUT_DIR.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/runs/profile/$(date +%Y%m%d-%H%M%S)}"
[[ $# -gt 0 ]] && shift
"$root/scripts/setup.sh"
py="$root/.venv/bin/python"
[[ -x "$root/.venv/bin/py-spy" ]] || "$py" -m pip install --quiet --disable-pip-version-check py-spy
mkdir -p "$out"
"$py" - "$out/scenario.yaml" <<'PY'
import sys
import yaml
from usm_sim.scenarios import resolve_scenario
data = yaml.safe_load(resolve_scenario("waypoint_navigation").read_text())
data.update(name="waypoint_navigation_profile", duration=60.0)
data.pop("stop", None)
open(sys.argv[1], "w").write(yaml.safe_dump(data))
PY
"$root/.venv/bin/usm_run_scenario" "$out/scenario.yaml" --out "$out/run" --no-analysis "$@" \
  > "$out/run.log" 2>&1 &
runner=$!
until grep -q "simulator released" "$out/run.log" 2>/dev/null; do
  kill -0 "$runner" 2>/dev/null || { cat "$out/run.log" >&2; exit 1; }
  sleep 0.5
done
sleep 3
for pid in $(pgrep -f -- "--out $out/run|$out/run/params"); do
  name=$(tr '\0' '\n' < "/proc/$pid/cmdline" | sed -n 2p | xargs basename)
  [[ $name == usm_* ]] || continue
  "$root/.venv/bin/py-spy" record -p "$pid" -d 10 -r 100 -f raw -o "$out/$name.txt" \
    --nonblocking > /dev/null 2>&1 &
done
wait "$runner" || true
sleep 1
"$py" "$root/benchmarks/profile_table.py" "$out" "$out/run.log"
