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
# each run's video (RUN/video.mp4, 8x real time, scripts/render.sh).
#
#   scripts/reproduce.sh --currents [--out DIR] [--set NODE.PARAM=V ...] [--render]
#
# instead runs straight_line_current and waypoint_navigation_current (thesis 6.2:
# ocean currents) with plain LOS and with integral LOS (integral_gain 0.25, the
# dynamic controller leaving sway to the current: kp, ki of v zero) and prints
# path deviation, thrust, steady-state error and crab angle side by side
# (DIR/currents/<scenario>/<los|ilos>, table in DIR/currents/table.md).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$root/runs/reproduce/$(date +%Y%m%d-%H%M%S)"
scenario="waypoint_navigation"
gains="both"
currents=false
render=false
extra=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --scenario) scenario="$2"; shift 2 ;;
    --gains) gains="$2"; shift 2 ;;
    --currents) currents=true; shift ;;
    --render) render=true; shift ;;
    --set) extra+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n '2,26p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
if $currents; then
  "$root/scripts/setup.sh"
  ilos=(--set wlos_guidance.integral_gain=0.25
        --set "dynamic_controller.kp=[2.0, 0.0, 2.0, 1.0, 1.0, 1.0]"
        --set "dynamic_controller.ki=[1.5, 0.0, 1.5, 0.6, 0.6, 0.6]")
  for name in straight_line_current waypoint_navigation_current; do
    for law in los ilos; do
      args=()
      [[ $law == ilos ]] && args=("${ilos[@]}")
      echo "reproduce.sh: $name with $law -> $out/currents/$name/$law"
      mkdir -p "$out/currents/$name"
      "$root/scripts/run_scenario.sh" "$name" --out "$out/currents/$name/$law" \
        ${args[@]+"${args[@]}"} ${extra[@]+"${extra[@]}"}
      if $render; then
        "$root/scripts/render.sh" "$out/currents/$name/$law" --speed 8 \
          --out "$out/currents/$name/$law/video.mp4"
      fi
    done
  done
  exec "$root/.venv/bin/python" - "$out/currents" <<'EOF'
import json
import math
import sys
from pathlib import Path

out = Path(sys.argv[1])
lines = ["| scenario | guidance | path deviation [m s] | thruster actuation [N s] | "
         "steady-state error [m] | crab angle [deg] |", "|---|---|---|---|---|---|"]
for name in ("straight_line_current", "waypoint_navigation_current"):
    for law, label in (("los", "LOS (DC integral sways)"), ("ilos", "ILOS (sway free)")):
        m = json.loads((out / name / law / "metrics.json").read_text())
        def fmt(key, scale=1.0, digits=4):
            value = m.get(key)
            return "never settled" if value is None else f"{scale * value:.{digits}f}"
        lines.append(f"| {name} | {label} | {fmt('path_deviation_integral', digits=1)} | "
                     f"{fmt('thruster_actuation_integral', digits=0)} | "
                     f"{fmt('steady_state_path_error')} | "
                     f"{fmt('steady_state_crab_angle', 180.0 / math.pi, 1)} |")
table = "\n".join(lines)
(out / "table.md").write_text(table + "\n")
print(table)
print(f"reproduce.sh: runs in {out}/<scenario>/<los|ilos>; table in {out}/table.md")
EOF
fi
case "$gains" in
  both) gain_sets=(table_5_1 tuned) ;;
  tuned|table_5_1) gain_sets=("$gains") ;;
  *) echo "reproduce.sh: --gains must be tuned, table_5_1 or both, got '$gains'" >&2; exit 2 ;;
esac
"$root/scripts/setup.sh"
for set in "${gain_sets[@]}"; do
gain_args=()
if [[ $set == table_5_1 ]]; then
  gain_args=(--set "dynamic_controller.kp=[0.5, 0.5, 0.5, 0.13, 0.12, 0.12]"
             --set "dynamic_controller.ki=[0.0, 0.0, 0.0, 0.13, 0.13, 0.13]")
fi
mkdir -p "$out/$set"
for case in disabled enabled; do
  flag=$([[ $case == enabled ]] && echo true || echo false)
  echo "reproduce.sh: $scenario, gains $set, configuration controller $case -> $out/$set/cc_$case"
  "$root/scripts/run_scenario.sh" "$scenario" --out "$out/$set/cc_$case" \
    --set "configuration_controller.enabled=$flag" ${gain_args[@]+"${gain_args[@]}"} \
    ${extra[@]+"${extra[@]}"}
  if $render; then
    "$root/scripts/render.sh" "$out/$set/cc_$case" --out "$out/$set/cc_$case/video.mp4" --speed 8
  fi
done
echo "reproduce.sh: gains $set"
"$root/.venv/bin/python" - "$out/$set" <<'EOF'
import json
import sys
from pathlib import Path

out = Path(sys.argv[1])
m = {case: json.loads((out / f"cc_{case}" / "metrics.json").read_text())
     for case in ("disabled", "enabled")}
thesis = {"path_deviation_integral": (162.3, 130.6), "thruster_actuation_integral": (2811.7, 2403.9)}
rows = [("Path deviation [m s]", "path_deviation_integral"),
        ("Thruster actuation [N s]", "thruster_actuation_integral")]
lines = ["| metric | CC disabled | CC active | active/disabled [%] | thesis: disabled, active, % |",
         "|---|---|---|---|---|"]
for label, key in rows:
    d, e = m["disabled"][key], m["enabled"][key]
    td, te = thesis[key]
    lines.append(f"| {label} | {d:.1f} | {e:.1f} | {100 * e / d:.1f} | "
                 f"{td}, {te}, {100 * te / td:.1f} |")
def fmt(value, digits=4):
    return "never settled" if value is None else f"{value:.{digits}f}"
key = "steady_state_path_error"
lines.append(f"| Steady-state path error after the last turn [m] | {fmt(m['disabled'][key])} | "
             f"{fmt(m['enabled'][key])} | | < 0.01 |")
lines.append(f"| Simulated time [s] | {m['disabled']['sim_time']:.1f} | "
             f"{m['enabled']['sim_time']:.1f} | | |")
table = "\n".join(lines)
(out / "table.md").write_text(table + "\n")
print(table)

# Figs. 5.4-5.5 of the thesis: both trajectories, path deviation and total thrust over time
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from usm_guidance.analysis.metrics import polyline_distance
from usm_guidance.analysis.reader import read_run

runs = {case: read_run(out / f"cc_{case}" / "bag") for case in ("disabled", "enabled")}
colors = {"disabled": "tab:blue", "enabled": "tab:red"}
fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
w = runs["disabled"].waypoints
axes[0].plot(w[:, 0], w[:, 1], "--", color="tab:orange", label="path")
axes[0].plot(w[:, 0], w[:, 1], "o", color="tab:orange", ms=4)
for case, run in runs.items():
    p = run.base_position
    axes[0].plot(p[:, 0], p[:, 1], color=colors[case], label=f"CC {case}")
    d, _ = polyline_distance(p, run.waypoints)
    axes[1].plot(run.odom_t, d, color=colors[case], label=f"CC {case}")
    axes[2].plot(run.thrust.t, np.abs(run.thrust.values).sum(axis=1), color=colors[case],
                 label=f"CC {case}", lw=0.8)
axes[0].set(xlabel="x [m]", ylabel="y [m]", title="base trajectory (xy)", aspect="equal")
axes[1].set(xlabel="t [s]", ylabel="d [m]", title="path deviation (distance to the path)")
axes[2].set(xlabel="t [s]", ylabel="sum |f_j| [N]", title="total thruster actuation")
for ax in axes:
    ax.grid(alpha=0.3)
    ax.legend()
fig.tight_layout()
fig.savefig(out / "comparison.png", dpi=110)
print(f"reproduce.sh: comparison plot {out / 'comparison.png'}")
print(f"\nreproduce.sh: runs and plots in {out}/cc_disabled and {out}/cc_enabled; table in {out}/table.md")
EOF
done
