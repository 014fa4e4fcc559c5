"""From a bag's arrays to the metrics and the time series the plots show.

Kinematic quantities (CAP and end-effector positions, link capsules) are
computed offline from the recorded ``/robot_description`` with
:class:`usm_motion_control.kinematics.UsmKinematics`, the base pose of
``/usm/odom`` and the joint angles of ``/usm/joint_states`` (the sample with
the same stamp, in lockstep every odometry stamp has one; otherwise the
nearest). Obstacle distances use :class:`usm_guidance.obstacle_distance.ObstacleSet`
(closed forms). See :mod:`.metrics` for the definitions.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .metrics import (
    CONVERGENCE_BAND,
    GOAL_TOLERANCE,
    actuation_integral,
    contact_entries,
    goal_metrics,
    path_metrics,
    polyline_distance,
    real_time,
    reversal_times,
    total_variation_rate,
)
from .reader import RunData

SIM_NODE = "usm_sim"
CA_NODE = "ca_planner"
METRIC_KEYS = ("path_deviation_integral", "thruster_actuation_integral", "saturation_reversals",
               "thrust_total_variation", "steady_state_path_error",
               "steady_state_crab_angle",
               "max_path_error_after_convergence", "convergence_time", "final_distance_to_goal",
               "time_to_goal", "min_cap_distance", "min_body_distance", "contacts",
               "capsule_contacts", "deadlocks", "escapes", "sim_time",
               "wall_time", "real_time_factor")


@dataclass
class Evaluation:
    metrics: dict[str, Any]
    path_distance: np.ndarray | None = None                  # per odom sample
    cap_t: np.ndarray | None = None                          # times of the kinematic samples
    cap_positions: dict[str, np.ndarray] = field(default_factory=dict)    # K x 3
    cap_distances: dict[str, np.ndarray] = field(default_factory=dict)    # K
    r_o: dict[str, float] = field(default_factory=dict)      # CAP or "all" -> R_o
    active_spans: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    reversals: list[float] = field(default_factory=list)     # s, saturation reversals


def _joint_rows(run: RunData, names: list[str]) -> np.ndarray | None:
    """Joint angles (canonical order ``names``) at every odometry sample."""
    js = run.joints
    if js is None or len(js) == 0 or any(n not in js.names for n in names):
        return None
    cols = [js.names.index(n) for n in names]
    idx = np.clip(np.searchsorted(js.t, run.odom_t), 0, len(js) - 1)
    prev = np.clip(idx - 1, 0, len(js) - 1)
    take_prev = np.abs(js.t[prev] - run.odom_t) < np.abs(js.t[idx] - run.odom_t)
    idx = np.where(take_prev, prev, idx)
    return js.values[idx][:, cols]


def _spans(t: np.ndarray, on: np.ndarray) -> list[tuple[float, float]]:
    spans, start = [], None
    for ti, flag in zip(t, on):
        if flag and start is None:
            start = ti
        elif not flag and start is not None:
            spans.append((float(start), float(ti)))
            start = None
    if start is not None:
        spans.append((float(start), float(t[-1])))
    return spans


def _ca_status(run: RunData, ev: Evaluation) -> None:
    """R_o and the active CA task spans from the CA planner's status."""
    samples = run.status_of(CA_NODE)
    if not samples:
        return
    t = np.array([s.t for s in samples])
    tasks: set[str] = set()
    per_sample = []
    for s in samples:
        active = {x for x in re.split(r"[,\s;]+", s.values.get("active_tasks", "")) if x}
        per_sample.append(active)
        tasks |= active
        for key, value in s.values.items():
            m = re.fullmatch(r"[Rr]_o(?:/(\w+))?", key)
            if m:
                try:
                    ev.r_o[m.group(1) or "all"] = float(value)
                except ValueError:
                    pass
    for task in sorted(tasks):
        ev.active_spans[task] = _spans(t, np.array([task in a for a in per_sample]))
    for key in ("deadlocks", "escapes"):            # ca_method whole_body: running counts
        counts = [s.values[key] for s in samples if key in s.values]
        if counts:
            try:
                ev.metrics[key] = int(counts[-1])
            except ValueError:
                pass


def _contacts(run: RunData) -> int | None:
    """Most simultaneous robot-obstacle contacts the simulator reported
    (its running maximum ``contacts_max`` where present, else ``contacts``)."""
    values = []
    for s in run.status_of(SIM_NODE):
        for key in ("contacts_max", "contacts"):
            if key in s.values:
                try:
                    values.append(int(float(s.values[key])))
                except ValueError:
                    pass
    return max(values) if values else None


def evaluate(run: RunData, band: float = CONVERGENCE_BAND,
             goal_tolerance: float = GOAL_TOLERANCE) -> Evaluation:
    """Every metric the bag's topics allow; ``None`` for the rest."""
    m: dict[str, Any] = {k: None for k in METRIC_KEYS}
    ev = Evaluation(m)
    t = run.odom_t
    have_odom = len(t) > 0
    if have_odom and run.waypoints is not None and len(run.waypoints) >= 2:
        pm = path_metrics(t, run.base_position, run.waypoints, band, run.base_quat)
        ev.path_distance = polyline_distance(run.base_position, run.waypoints)[0]
        m.update(path_deviation_integral=pm.path_deviation_integral,
                 convergence_time=pm.convergence_time,
                 max_path_error_after_convergence=pm.max_path_error_after_convergence,
                 steady_state_path_error=pm.steady_state_path_error,
                 steady_state_crab_angle=pm.steady_state_crab_angle)
    if run.thrust is not None and len(run.thrust) > 0:
        m["thruster_actuation_integral"] = actuation_integral(run.thrust.t, run.thrust.values)
        ev.reversals = reversal_times(run.thrust.t, run.thrust.values)
        m["saturation_reversals"] = len(ev.reversals)
        m["thrust_total_variation"] = total_variation_rate(run.thrust.t, run.thrust.values)

    kin = None
    q = None
    if have_odom and run.urdf:
        from usm_motion_control.kinematics import UsmKinematics
        kin = UsmKinematics(run.urdf)
        q = _joint_rows(run, kin.joint_names)
    if kin is not None and q is not None:
        obstacles = None
        if run.obstacles:
            from usm_guidance.obstacle_distance import ObstacleSet
            from usm_guidance.whole_body import min_body_distance
            obstacles = ObstacleSet(run.obstacles)
        ee = np.zeros((len(t), 3))
        caps = {name: np.zeros((len(t), 3)) for name in kin.cap_names}
        dists = {name: np.zeros(len(t)) for name in kin.cap_names}
        body = np.full(len(t), np.inf)
        for k in range(len(t)):
            kin.update(run.base_position[k], run.base_quat[k], q[k])
            ee[k] = kin.position("end_effector")
            for name in kin.cap_names:
                caps[name][k] = kin.position(name)
                if obstacles is not None:
                    dists[name][k] = obstacles.closest(caps[name][k]).distance
            if obstacles is not None:
                body[k] = min_body_distance(kin, obstacles)
        ev.cap_t, ev.cap_positions = t, caps
        if obstacles is not None:
            ev.cap_distances = dists
            m["min_cap_distance"] = {n: float(np.min(d)) for n, d in dists.items()}
            if kin.link_cylinders:
                m["min_body_distance"] = float(np.min(body))
                m["capsule_contacts"] = contact_entries(body)
        if run.goal is not None:
            final, when = goal_metrics(t, np.linalg.norm(ee - run.goal, axis=1), goal_tolerance)
            m.update(final_distance_to_goal=final, time_to_goal=when)
    if (m["final_distance_to_goal"] is None and run.goal is None and have_odom
            and run.waypoints is not None):
        final, when = goal_metrics(t, np.linalg.norm(run.base_position - run.waypoints[-1], axis=1),
                                   goal_tolerance)
        m.update(final_distance_to_goal=final, time_to_goal=when)
    m["goal_reference"] = ("end_effector_to_goal" if run.goal is not None
                           else "base_to_last_waypoint" if run.waypoints is not None else None)
    m["contacts"] = _contacts(run)
    sim, wall, rtf = real_time(run.clock, run.clock_log)
    if sim is None and have_odom and len(t) >= 2:
        sim = float(t[-1] - t[0])
    m.update(sim_time=sim, wall_time=wall, real_time_factor=rtf)
    _ca_status(run, ev)
    m["convergence_band"] = band
    m["goal_tolerance"] = goal_tolerance
    return ev


def null_reasons(run: RunData, metrics: dict[str, Any]) -> dict[str, str]:
    """Why each metric of :data:`METRIC_KEYS` that is None could not be computed:
    the first input it needs that the bag lacks, else that the run never got there
    (e.g. a convergence time when the base never entered the band)."""
    odom = "no /usm/odom samples" if len(run.odom_t) == 0 else None
    path = "no accepted path (/usm/path_active, or a valid /usm/path)" \
        if run.waypoints is None else None
    model = ("no /robot_description" if not run.urdf else
             "no /usm/joint_states with every joint" if run.joints is None else None)
    obstacles = "no obstacles in /usm/obstacles" if not run.obstacles else None
    goal = "no accepted goal and no path" if run.goal is None and run.waypoints is None else None
    goal_model = model if run.goal is not None else None
    clock = "no /clock" if len(run.clock) < 2 else None
    needs = {
        "thruster_actuation_integral": ["no /usm/thrust samples" if run.thrust is None else None],
        "saturation_reversals": ["no /usm/thrust samples" if run.thrust is None else None],
        "thrust_total_variation": ["no /usm/thrust samples" if run.thrust is None else None],
        "final_distance_to_goal": [odom, goal, goal_model],
        "time_to_goal": [odom, goal, goal_model],
        "min_cap_distance": [odom, model, obstacles],
        "min_body_distance": [odom, model, obstacles],
        "contacts": ["no contact count in the simulator's /usm/status"],
        "capsule_contacts": [odom, model, obstacles],
        "deadlocks": ["no deadlock count in the CA planner's /usm/status (ca_method whole_body "
                      "reports it)"],
        "escapes": ["no escape count in the CA planner's /usm/status (ca_method whole_body "
                    "reports it)"],
        "sim_time": [odom if clock else None],
        "wall_time": [clock],
        "real_time_factor": [clock],
    }
    reasons = {}
    for key in METRIC_KEYS:
        if metrics.get(key) is None:
            missing = [why for why in needs.get(key, [odom, path]) if why is not None]
            reasons[key] = missing[0] if missing else "not reached in this run"
    return reasons
