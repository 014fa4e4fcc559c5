#!/usr/bin/env bash
# Reproduce the collision-avoidance results of thesis section 5.4 (Figs. 5.10-5.14):
# run the six shipped scenarios in lockstep and print, beside the thesis's numbers,
# per scenario: goal reached and the time, final end-effector distance to the goal,
# the minimum distance of each CAP to the obstacles, the whole-body minimum distance
# (link capsules) and the contacts counted by the simulator.
#
#   scripts/reproduce_ca.sh [--out DIR] [--only NAME[,NAME..]] [--set NODE.PARAM=V ...] [--render]
#
# DIR defaults to runs/reproduce_ca/<timestamp>; each run goes to DIR/<scenario>
# (bag, metrics.json, plots/ with ee_active.png and snapshots.png). The table is
# also written to DIR/table.md. --render also writes each run's video
# (DIR/<scenario>/video.mp4, 4x real time, side view, scripts/render.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$root/runs/reproduce_ca/$(date +%Y%m%d-%H%M%S)"
scenarios=(single_obstacle_head_only single_obstacle_all_caps gain_low gain_high
           arbitrary_obstacle cluttered)
extra=()
render=false
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --only) IFS=, read -r -a scenarios <<< "$2"; shift 2 ;;
    --set) extra+=(--set "$2"); shift 2 ;;
    --render) render=true; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "reproduce_ca.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
"$root/scripts/setup.sh"
mkdir -p "$out"
failed=()
for name in "${scenarios[@]}"; do
  echo "reproduce_ca.sh: $name -> $out/$name"
  mkdir -p "$out/$name"
  if ! "$root/scripts/run_scenario.sh" "$name" --out "$out/$name" ${extra[@]+"${extra[@]}"} \
      2>&1 | tee "$out/$name/run_scenario.txt"; then
    echo "reproduce_ca.sh: $name FAILED (logs in $out/$name)" >&2
    failed+=("$name")
  elif $render; then
    "$root/scripts/render.sh" "$out/$name" --out "$out/$name/video.mp4" --camera side
  fi
done
"$root/.venv/bin/python" - "$out" "${scenarios[@]}" <<'EOF'
import json
import re
import sys
from pathlib import Path

out, names = Path(sys.argv[1]), sys.argv[2:]
# What the thesis reports (section 5.4): closest distance of the end-effector for
# Fig. 5.11; "no collisions" and "keeps R_o" statements for the others.
thesis = {
    "single_obstacle_head_only": "goal reached, no collision; rear much closer than R_o = 1",
    "single_obstacle_all_caps": "goal reached, no collision; all CAPs keep about R_o = 1",
    "gain_low": "closest end-effector distance 0.99 m (R_o = 2)",
    "gain_high": "closest end-effector distance 1.54 m (R_o = 2)",
    "arbitrary_obstacle": "goal reached; all CAPs keep R_o = 1",
    "cluttered": "goal reached, no collision; some CAPs fairly close (R_o = 0.5)",
}


def fmt(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


lines = ["| scenario | goal reached (t [s]) | dist. to goal at the stop [m] | min dist. head / base / tail [m] "
         "| whole-body min [m] | contacts | thesis |",
         "|---|---|---|---|---|---|---|"]
for name in names:
    path = out / name / "metrics.json"
    if not path.exists():
        lines.append(f"| {name} | run failed | | | | | {thesis.get(name, '')} |")
        continue
    m = json.loads(path.read_text())
    caps = m.get("min_cap_distance") or {}
    # the runner's stop condition, evaluated live on every tick (the bag may end a few
    # ticks before the stopping one), else the analysis's first time within tolerance
    log = (out / name / "run_scenario.txt").read_text() if (out / name / "run_scenario.txt").exists() else ""
    stop = re.search(r"stopped: end-effector within [0-9.]+ m of the goal \(([0-9.]+) m\) at t = ([0-9.]+) s", log)
    when = float(stop.group(2)) if stop else m.get("time_to_goal")
    final = float(stop.group(1)) if stop else m.get("final_distance_to_goal")
    reached = "yes" if when is not None else "no"
    lines.append(
        f"| {name} | {reached} ({fmt(when, 1)}) | {fmt(final)} "
        f"| {' / '.join(fmt(caps.get(c)) for c in ('cap_head', 'cap_base', 'cap_tail'))} "
        f"| {fmt(m.get('min_body_distance'))} | {m.get('contacts', '-')} | {thesis.get(name, '')} |")
table = "\n".join(lines)
(out / "table.md").write_text(table + "\n")
print(table)
print(f"\nreproduce_ca.sh: runs and plots in {out}/<scenario>; table in {out}/table.md")
EOF
# Figures the run analysis does not draw: Fig. 5.11's end-effector path, red where its CA
# task is active (plots/ee_active.png), and Fig. 5.14's body snapshots (plots/snapshots.png).
"$root/.venv/bin/python" - "$out" "${scenarios[@]}" <<'PYEOF'
import sys
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from usm_guidance.analysis.evaluate import evaluate
from usm_guidance.analysis.plots import _draw_obstacles
from usm_guidance.analysis.reader import read_run
from usm_motion_control.kinematics import UsmKinematics

out, names = Path(sys.argv[1]), sys.argv[2:]
for name in names:
    if not (out / name / "metrics.json").exists():
        continue
    run = read_run(out / name / "bag")
    ev = evaluate(run)
    r_o = ev.r_o.get("cap_head") or ev.r_o.get("all")
    plots = out / name / "plots"
    # Fig. 5.11: end-effector path in xy, red while tau_CA,e is active
    t, ee = ev.cap_t, ev.cap_positions["cap_head"]
    active = np.zeros(len(t), bool)
    for a, b in ev.active_spans.get("cap_head", []):
        active |= (t >= a) & (t <= b)
    fig, ax = plt.subplots(figsize=(7, 5))
    _draw_obstacles(ax, run, (0, 1), r_o)
    for k in range(len(t) - 1):
        ax.plot(ee[k:k + 2, 0], ee[k:k + 2, 1], color="tab:red" if active[k] else "tab:blue", lw=2)
    ax.plot(*run.goal[:2], "o", color="tab:red")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal",
           title=f"{name}: end-effector, red = CA task active (R_o = {r_o:g} m dashed)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(plots / "ee_active.png", dpi=110)
    plt.close(fig)
    # Fig. 5.14: body snapshots at six instants, xy and xz
    kin = UsmKinematics(run.urdf)
    chain = ["rear"] + [f"joint_{k}_frame" for k in range(1, kin.n_joints + 1)] + ["end_effector"]
    col = [run.joints.names.index(j) for j in kin.joint_names]
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    instants = np.linspace(0, len(run.odom_t) - 1, 6).astype(int)
    colours = plt.cm.viridis(np.linspace(0, 1, len(instants)))
    for view, (ax, dims) in enumerate(zip(axes, ((0, 1), (0, 2)))):
        _draw_obstacles(ax, run, dims)
        for colour, k in zip(colours, instants):
            j = min(np.searchsorted(run.joints.t, run.odom_t[k]), len(run.joints.t) - 1)
            kin.update(run.base_position[k], run.base_quat[k], run.joints.values[j, col])
            pts = np.array([kin.position(f) for f in chain])
            caps = np.array([kin.position(c) for c in kin.cap_names])
            ax.plot(pts[:, dims[0]], pts[:, dims[1]], "-", color=colour, lw=2.5,
                    label=f"t = {run.odom_t[k]:.0f} s" if view == 0 else None)
            ax.plot(caps[:, dims[0]], caps[:, dims[1]], "o", color="tab:red", ms=3)
        ax.plot(run.goal[dims[0]], run.goal[dims[1]], "*", color="tab:red", ms=10)
        ax.set(xlabel="x [m]", ylabel="yz"[view] + " [m]", aspect="equal")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{name}: body snapshots (CAPs red)")
    fig.tight_layout()
    fig.savefig(plots / "snapshots.png", dpi=110)
    plt.close(fig)
    print(f"reproduce_ca.sh: {plots}/ee_active.png, {plots}/snapshots.png")
PYEOF
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "reproduce_ca.sh: failed runs: ${failed[*]}" >&2
  exit 1
fi
