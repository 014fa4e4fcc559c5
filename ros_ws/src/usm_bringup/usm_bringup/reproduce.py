"""``usm_reproduce``: the thesis's studies, run and tabulated beside the thesis's numbers.

    usm_reproduce path_following [--out DIR] [--gains tuned|table_5_1|both]
                                 [--scenario NAME_OR_FILE] [--set NODE.PARAM=V ...] [--render]
    usm_reproduce path_following --currents [--out DIR] [--set NODE.PARAM=V ...] [--render]
    usm_reproduce collision_avoidance [--out DIR] [--only NAME[,NAME..]]
                                      [--set NODE.PARAM=V ...] [--render]

``scripts/reproduce.sh`` and ``scripts/reproduce_ca.sh`` are these two subcommands.
Each run is one ``usm_run_scenario SCENARIO --out RUN --set ...``; the tables are
built from each run's ``metrics.json``.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from .processes import find_executable

Metrics = Mapping[str, Any]

# The checkout: scripts/setup.sh puts the venv that runs this at <checkout>/.venv.
CHECKOUT = Path(sys.executable).parents[2]


@dataclass(frozen=True)
class ThesisPair:
    """A thesis metric with the configuration controller disabled and active."""
    disabled: float
    active: float


@dataclass(frozen=True)
class Gains:
    """Dynamic-controller gains, per DOF (u, v, w, p, q, r)."""
    kp: tuple[float, ...]
    ki: tuple[float, ...]

    def overrides(self) -> list[str]:
        return [f"dynamic_controller.kp={list(self.kp)}", f"dynamic_controller.ki={list(self.ki)}"]


# Thesis Table 5.2: waypoint_navigation, CC disabled and active.
TABLE_5_2 = {
    "path_deviation_integral": ThesisPair(162.3, 130.6),
    "thruster_actuation_integral": ThesisPair(2811.7, 2403.9),
}
TABLE_5_2_ROWS = (("Path deviation [m s]", "path_deviation_integral"),
                  ("Thruster actuation [N s]", "thruster_actuation_integral"))
# Thesis section 5.3.2: steady-state path error after the last turn below 1 cm.
THESIS_STEADY_STATE = "< 0.01"
# Thesis Table 5.1: the dynamic controller's gains as printed, its K_D read as K_I.
TABLE_5_1_GAINS = Gains(kp=(0.5, 0.5, 0.5, 0.13, 0.12, 0.12), ki=(0.0, 0.0, 0.0, 0.13, 0.13, 0.13))
GAIN_SETS = {"table_5_1": TABLE_5_1_GAINS, "tuned": None}     # tuned: the scenario's own
GAIN_CHOICES = {"both": ("table_5_1", "tuned"), "table_5_1": ("table_5_1",), "tuned": ("tuned",)}
CC_CASES = {"disabled": "false", "enabled": "true"}           # -> configuration_controller.enabled

# Thesis section 6.2 (ocean currents, future work: integral LOS). Integral gain sigma
# 0.25 m/s and the scenarios' tuned gains with sway (v) left to the current: the project's.
CURRENT_SCENARIOS = ("straight_line_current", "waypoint_navigation_current")
GUIDANCE = {"los": "LOS (DC integral sways)", "ilos": "ILOS (sway free)"}
ILOS_GAINS = Gains(kp=(2.0, 0.0, 2.0, 1.0, 1.0, 1.0), ki=(1.5, 0.0, 1.5, 0.6, 0.6, 0.6))
ILOS_OVERRIDES = ("wlos_guidance.integral_gain=0.25", *ILOS_GAINS.overrides())
CURRENT_COLUMNS = (("path_deviation_integral", 1, 1.0), ("thruster_actuation_integral", 0, 1.0),
                   ("steady_state_path_error", 4, 1.0),
                   ("steady_state_crab_angle", 1, 180.0 / math.pi))   # (metric, digits, scale)

# Thesis section 5.4 (Figs. 5.10-5.14): what it reports per scenario; closest
# end-effector distances from Fig. 5.11, the others are statements of its text.
CA_THESIS = {
    "single_obstacle_head_only": "goal reached, no collision; rear much closer than R_o = 1",  # Fig. 5.10a
    "single_obstacle_all_caps": "goal reached, no collision; all CAPs keep about R_o = 1",  # Fig. 5.10b
    "gain_low": "closest end-effector distance 0.99 m (R_o = 2)",                # Fig. 5.11, K_CA = 0.1
    "gain_high": "closest end-effector distance 1.54 m (R_o = 2)",               # Fig. 5.11, K_CA = 2
    "arbitrary_obstacle": "goal reached; all CAPs keep R_o = 1",                 # Fig. 5.12
    "cluttered": "goal reached, no collision; some CAPs fairly close (R_o = 0.5)",  # Figs. 5.13-5.14
}
CA_SCENARIOS = tuple(CA_THESIS)                                   # the run order
CAPS = ("cap_head", "cap_base", "cap_tail")
# The runner's stop line when the end-effector reached the goal (checked live every tick).
GOAL_STOP = re.compile(r"stopped: end-effector within [0-9.]+ m of the goal \(([0-9.]+) m\) "
                       r"at t = ([0-9.]+) s")


@dataclass(frozen=True)
class Run:
    """One scenario run: what to print before it, its runner arguments and folder."""
    announce: str
    scenario: str
    out: Path
    overrides: tuple[str, ...] = ()

    def command(self) -> list[str]:
        sets = [arg for value in self.overrides for arg in ("--set", value)]
        return [str(find_executable("usm_run_scenario", "usm_bringup")), self.scenario,
                "--out", str(self.out), *sets]

    def render_command(self, *options: str) -> list[str]:
        return [str(find_executable("usm_render", "usm_guidance")), str(self.out),
                "--out", str(self.out / "video.mp4"), *options]


# -- tables (pure) -------------------------------------------------------------------

def percent(part: float, whole: float) -> float:
    """``part`` as a percentage of ``whole`` (CC active / disabled)."""
    return 100 * part / whole


def _number(value: float | None, digits: int, missing: str, scale: float = 1.0) -> str:
    return missing if value is None else f"{scale * value:.{digits}f}"


def cc_table(disabled: Metrics, enabled: Metrics) -> str:
    """Table 5.2: one gain set's runs with the CC disabled and enabled, beside the thesis."""
    lines = ["| metric | CC disabled | CC active | active/disabled [%] | thesis: disabled, active, % |",
             "|---|---|---|---|---|"]
    for label, key in TABLE_5_2_ROWS:
        d, e, thesis = disabled[key], enabled[key], TABLE_5_2[key]
        lines.append(f"| {label} | {d:.1f} | {e:.1f} | {percent(e, d):.1f} | "
                     f"{thesis.disabled}, {thesis.active}, {percent(thesis.active, thesis.disabled):.1f} |")
    key = "steady_state_path_error"
    lines.append(f"| Steady-state path error after the last turn [m] | "
                 f"{_number(disabled[key], 4, 'never settled')} | "
                 f"{_number(enabled[key], 4, 'never settled')} | | {THESIS_STEADY_STATE} |")
    lines.append(f"| Simulated time [s] | {disabled['sim_time']:.1f} | {enabled['sim_time']:.1f} | | |")
    return "\n".join(lines)


def currents_table(metrics: Mapping[tuple[str, str], Metrics]) -> str:
    """Section 6.2: LOS against ILOS per current scenario; ``metrics[(scenario, law)]``."""
    lines = ["| scenario | guidance | path deviation [m s] | thruster actuation [N s] | "
             "steady-state error [m] | crab angle [deg] |", "|---|---|---|---|---|---|"]
    for name in CURRENT_SCENARIOS:
        for law, label in GUIDANCE.items():
            m = metrics[(name, law)]
            cells = [_number(m.get(key), digits, "never settled", scale)
                     for key, digits, scale in CURRENT_COLUMNS]
            lines.append(f"| {name} | {label} | {' | '.join(cells)} |")
    return "\n".join(lines)


def goal_stop(log: str) -> tuple[float, float] | None:
    """(distance to the goal [m], time [s]) from the runner's goal stop line, if it has one."""
    stop = GOAL_STOP.search(log)
    return (float(stop.group(1)), float(stop.group(2))) if stop else None


def ca_row(name: str, metrics: Metrics | None, log: str) -> str:
    """One scenario's row; ``metrics`` None: the run failed. The runner's live stop line
    (``log``) wins over the analysis, whose bag may end a few ticks before it."""
    thesis = CA_THESIS.get(name, "")
    if metrics is None:
        return f"| {name} | run failed | | | | | {thesis} |"
    stop = goal_stop(log)
    final, when = stop if stop else (metrics.get("final_distance_to_goal"), metrics.get("time_to_goal"))
    caps = metrics.get("min_cap_distance") or {}
    return (f"| {name} | {'yes' if when is not None else 'no'} ({_number(when, 1, '-')}) "
            f"| {_number(final, 2, '-')} "
            f"| {' / '.join(_number(caps.get(c), 2, '-') for c in CAPS)} "
            f"| {_number(metrics.get('min_body_distance'), 2, '-')} "
            f"| {metrics.get('contacts', '-')} | {thesis} |")


def ca_table(rows: Sequence[str]) -> str:
    """Section 5.4's table from :func:`ca_row` rows."""
    return "\n".join(["| scenario | goal reached (t [s]) | dist. to goal at the stop [m] "
                      "| min dist. head / base / tail [m] | whole-body min [m] | contacts | thesis |",
                      "|---|---|---|---|---|---|---|", *rows])


# -- run lists (pure) ------------------------------------------------------------------

def cc_runs(out: Path, gains: str, scenario: str, extra: Sequence[str]) -> dict[Path, list[Run]]:
    """Per gain set, its folder ``out/<set>`` and the CC-disabled and CC-enabled runs in it."""
    plan = {}
    for name in GAIN_CHOICES[gains]:
        gain_set = GAIN_SETS[name]
        gain_overrides = gain_set.overrides() if gain_set else []
        plan[out / name] = [Run(f"{scenario}, gains {name}, configuration controller {case} -> "
                                f"{out / name / f'cc_{case}'}", scenario, out / name / f"cc_{case}",
                                (f"configuration_controller.enabled={flag}", *gain_overrides, *extra))
                            for case, flag in CC_CASES.items()]
    return plan


def currents_runs(out: Path, extra: Sequence[str]) -> list[Run]:
    """LOS and ILOS for each current scenario, in ``out/<scenario>/<los|ilos>``."""
    return [Run(f"{name} with {law} -> {out / name / law}", name, out / name / law,
                (*(ILOS_OVERRIDES if law == "ilos" else ()), *extra))
            for name in CURRENT_SCENARIOS for law in GUIDANCE]


def ca_runs(out: Path, names: Sequence[str], extra: Sequence[str]) -> list[Run]:
    """One run per scenario, in ``out/<scenario>``."""
    return [Run(f"{name} -> {out / name}", name, out / name, tuple(extra)) for name in names]


def plan(args: argparse.Namespace) -> dict[Path, list[Run]]:
    """What the parsed command line runs: each table's folder and its runs, in run order."""
    extra = args.set or []
    if args.command == "collision_avoidance":
        return {args.out: ca_runs(args.out, args.only, extra)}
    if args.currents:
        return {args.out / "currents": currents_runs(args.out / "currents", extra)}
    return cc_runs(args.out, args.gains, args.scenario, extra)


# -- folders: load metrics, write tables -------------------------------------------------

def _metrics(folder: Path) -> dict[str, Any]:
    return json.loads((folder / "metrics.json").read_text())


def write_cc_table(folder: Path) -> str:
    """Table 5.2 of ``folder/cc_disabled`` and ``folder/cc_enabled`` into ``folder/table.md``."""
    table = cc_table(_metrics(folder / "cc_disabled"), _metrics(folder / "cc_enabled"))
    (folder / "table.md").write_text(table + "\n")
    return table


def write_currents_table(folder: Path) -> str:
    """The currents table of ``folder/<scenario>/<law>`` into ``folder/table.md``."""
    table = currents_table({(name, law): _metrics(folder / name / law)
                            for name in CURRENT_SCENARIOS for law in GUIDANCE})
    (folder / "table.md").write_text(table + "\n")
    return table


def write_ca_table(folder: Path, names: Sequence[str]) -> str:
    """The collision-avoidance table of ``folder/<scenario>`` into ``folder/table.md``."""
    rows = []
    for name in names:
        run, log = folder / name, folder / name / "run_scenario.txt"
        rows.append(ca_row(name, _metrics(run) if (run / "metrics.json").exists() else None,
                           log.read_text() if log.exists() else ""))
    table = ca_table(rows)
    (folder / "table.md").write_text(table + "\n")
    return table


# -- figures (matplotlib and the analysis imported only to draw) ---------------------

def plot_cc_comparison(folder: Path) -> Path:
    """Figs. 5.4-5.5: both runs' trajectories, path deviation and total thrust over time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from usm_guidance.analysis.metrics import polyline_distance
    from usm_guidance.analysis.reader import read_run

    runs = {case: read_run(folder / f"cc_{case}" / "bag") for case in CC_CASES}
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
    path = folder / "comparison.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_ca_figures(run_folder: Path) -> Path:
    """Fig. 5.11's end-effector path, red while its CA task is active (plots/ee_active.png),
    and Fig. 5.14's body snapshots (plots/snapshots.png); returns the plots folder."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from usm_guidance.analysis.evaluate import evaluate
    from usm_guidance.analysis.plots import draw_obstacles
    from usm_guidance.analysis.reader import read_run
    from usm_motion_control.kinematics import UsmKinematics

    name = run_folder.name
    run = read_run(run_folder / "bag")
    ev = evaluate(run)
    r_o = ev.r_o.get("cap_head") or ev.r_o.get("all")
    plots = run_folder / "plots"
    t, ee = ev.cap_t, ev.cap_positions["cap_head"]
    active = np.zeros(len(t), bool)
    for a, b in ev.active_spans.get("cap_head", []):
        active |= (t >= a) & (t <= b)
    fig, ax = plt.subplots(figsize=(7, 5))
    draw_obstacles(ax, run, (0, 1), r_o)
    for k in range(len(t) - 1):
        ax.plot(ee[k:k + 2, 0], ee[k:k + 2, 1], color="tab:red" if active[k] else "tab:blue", lw=2)
    ax.plot(*run.goal[:2], "o", color="tab:red")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal",
           title=f"{name}: end-effector, red = CA task active (R_o = {r_o:g} m dashed)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(plots / "ee_active.png", dpi=110)
    plt.close(fig)

    kin = UsmKinematics(run.urdf)
    chain = ["rear"] + [f"joint_{k}_frame" for k in range(1, kin.n_joints + 1)] + ["end_effector"]
    col = [run.joints.names.index(j) for j in kin.joint_names]
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    instants = np.linspace(0, len(run.odom_t) - 1, 6).astype(int)
    colours = plt.cm.viridis(np.linspace(0, 1, len(instants)))
    for view, (ax, dims) in enumerate(zip(axes, ((0, 1), (0, 2)))):
        draw_obstacles(ax, run, dims)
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
    return plots


# -- orchestration -------------------------------------------------------------------

def _check(command: list[str]) -> None:
    """Run ``command`` with its output streamed; its failure ends this one with its code."""
    code = subprocess.run(command).returncode
    if code != 0:
        raise SystemExit(code)


def _run_logged(run: Run, log: Path) -> bool:
    """Run the scenario, its stdout and stderr streamed and copied to ``log``; True if it passed."""
    with log.open("wb") as copy, subprocess.Popen(run.command(), stdout=subprocess.PIPE,
                                                  stderr=subprocess.STDOUT) as proc:
        for line in iter(proc.stdout.readline, b""):
            sys.stdout.buffer.write(line)
            sys.stdout.buffer.flush()
            copy.write(line)
    return proc.returncode == 0


def _start(run: Run, prefix: str) -> None:
    print(f"{prefix}: {run.announce}", flush=True)
    run.out.parent.mkdir(parents=True, exist_ok=True)


def path_following(args: argparse.Namespace) -> int:
    """scripts/reproduce.sh: Table 5.2 per gain set, or with --currents section 6.2's table."""
    for folder, runs in plan(args).items():
        for run in runs:
            _start(run, "reproduce.sh")
            _check(run.command())
            if args.render:
                _check(run.render_command("--speed", "8"))
        if args.currents:
            print(write_currents_table(folder))
            print(f"reproduce.sh: runs in {folder}/<scenario>/<los|ilos>; table in {folder}/table.md")
            continue
        print(f"reproduce.sh: gains {folder.name}")
        print(write_cc_table(folder), flush=True)
        print(f"reproduce.sh: comparison plot {plot_cc_comparison(folder)}")
        print(f"\nreproduce.sh: runs and plots in {folder}/cc_disabled and {folder}/cc_enabled; "
              f"table in {folder}/table.md")
    return 0


def collision_avoidance(args: argparse.Namespace) -> int:
    """scripts/reproduce_ca.sh: section 5.4's scenarios, their table and two figures each."""
    failed = []
    for run in plan(args)[args.out]:
        _start(run, "reproduce_ca.sh")
        run.out.mkdir(exist_ok=True)
        if not _run_logged(run, run.out / "run_scenario.txt"):
            print(f"reproduce_ca.sh: {run.scenario} FAILED (logs in {run.out})", file=sys.stderr)
            failed.append(run.scenario)
        elif args.render:
            _check(run.render_command("--camera", "side"))
    print(write_ca_table(args.out, args.only))
    print(f"\nreproduce_ca.sh: runs and plots in {args.out}/<scenario>; table in {args.out}/table.md",
          flush=True)
    for name in args.only:
        if (args.out / name / "metrics.json").exists():
            plots = plot_ca_figures(args.out / name)
            print(f"reproduce_ca.sh: {plots}/ee_active.png, {plots}/snapshots.png", flush=True)
    if failed:
        print(f"reproduce_ca.sh: failed runs: {' '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _names(text: str) -> list[str]:
    names = [name for name in text.split(",") if name]
    if not names:
        raise argparse.ArgumentTypeError("give at least one scenario name")
    return names


def default_out(kind: str) -> Path:
    """``<checkout>/runs/<kind>/<timestamp>``."""
    return CHECKOUT / "runs" / kind / datetime.now().strftime("%Y%m%d-%H%M%S")


def parser() -> tuple[argparse.ArgumentParser, dict[str, argparse.ArgumentParser]]:
    """The CLI and its subcommands' parsers (by name)."""
    top = argparse.ArgumentParser(prog="usm_reproduce", allow_abbrev=False, description=(
        "The thesis's studies, run and tabulated beside the thesis's numbers."))
    sub = top.add_subparsers(dest="command", required=True)
    pf = sub.add_parser("path_following", allow_abbrev=False,
                        help="Table 5.2 (scripts/reproduce.sh), or section 6.2 with --currents",
                        description="Table 5.2: SCENARIO with the configuration controller "
                                    "disabled and enabled, per gain set (DIR/<gains>/cc_disabled, "
                                    "cc_enabled, table.md, comparison.png). --currents: LOS "
                                    "against ILOS in currents (DIR/currents/<scenario>/<los|ilos>, "
                                    "DIR/currents/table.md).")
    pf.add_argument("--out", type=Path, default=None, metavar="DIR",
                    help="output folder (runs/reproduce/<timestamp>)")
    pf.add_argument("--gains", choices=tuple(GAIN_CHOICES), default="both",
                    help="table_5_1: Table 5.1's gains; tuned: the scenario's (both)")
    pf.add_argument("--scenario", default="waypoint_navigation", metavar="NAME_OR_FILE")
    pf.add_argument("--currents", action="store_true",
                    help="straight_line_current and waypoint_navigation_current, LOS and ILOS")
    pf.set_defaults(run=path_following, kind="reproduce")
    ca = sub.add_parser("collision_avoidance", allow_abbrev=False,
                        help="section 5.4 (scripts/reproduce_ca.sh)",
                        description="Section 5.4: each scenario into DIR/<scenario> (with "
                                    "plots/ee_active.png, plots/snapshots.png), DIR/table.md.")
    ca.add_argument("--out", type=Path, default=None, metavar="DIR",
                    help="output folder (runs/reproduce_ca/<timestamp>)")
    ca.add_argument("--only", type=_names, default=list(CA_SCENARIOS), metavar="NAME[,NAME..]",
                    help="these scenarios (all six)")
    ca.set_defaults(run=collision_avoidance, kind="reproduce_ca")
    for p in (pf, ca):
        p.add_argument("--set", action="append", metavar="NODE.PARAM=V",
                       help="an override for every run (repeatable)")
        p.add_argument("--render", action="store_true", help="each run's video, RUN/video.mp4")
    return top, {"path_following": pf, "collision_avoidance": ca}


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The arguments, ``--out`` defaulted; an unknown argument exits with code 2."""
    top, subs = parser()
    args, unknown = top.parse_known_args(argv)
    if unknown:
        subs[args.command].error(f"unknown argument {unknown[0]} (see --help)")
    if args.out is None:
        args.out = default_out(args.kind)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
