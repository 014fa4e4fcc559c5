"""The inverse-kinematics collision-avoidance planner of section 4.2.1 (eqs. 4.16-4.20).

One CA task per collision avoidance point (CAP; Fig. 5.9): the position-norm task
of eqs. 4.16-4.18, with the sign of eq. 4.17 derived, not printed
(:class:`usm_motion_control.tasks.PositionNormTask`), to the closest obstacle
surface point (:mod:`usm_guidance.obstacle_distance`); the active ones, switched by
eqs. 4.19-4.20 (:mod:`usm_guidance.ca_activation`), stacked by SRMTP (eq. 3.5)
above a directional task that drives the end-effector to the goal, and split at
the base (section 4.2.1, :func:`usm_motion_control.chains.solve_split` with
``with_base=True``). ``ca_per_part`` (an extension) gives each CAP one task per
obstacle part. ``method="whole_body"`` (beyond the thesis, section 6.2): set-based
clearance tasks of every link capsule and the joint limits
(:mod:`usm_guidance.whole_body`, :mod:`usm_motion_control.set_based`) and a
deadlock escape (:mod:`usm_guidance.deadlock`); :meth:`CaPlanner.follow` puts the
same set tasks above the path-following guidance's commands.

Frames: positions in ``world``; the base twist is body-fixed (``base_link``,
eq. 2.4). Pure: no rclpy.

The algorithm, where it departs from the printed equations, and its measured
defaults (the 0.4 m/s approach speed, the chatter that ``ca_per_part`` removes):
docs/collision_avoidance.md, "The algorithm, and where it departs from the
printed equations".
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from usm_motion_control.chains import chain_of_frame, solve_split
from usm_motion_control.joint_integration import integrate_joint_reference
from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.rate_limit import rate_limited
from usm_motion_control.set_based import SetTask, solve_set_based
from usm_motion_control.tasks import JointTask, PositionNormTask, TaskTerms
from usm_msgs_py.limits import MAX_COORDINATE

from .ca_activation import CapObservation, update_active_set
from .deadlock import DeadlockParams, ProgressMonitor, plan_detour
from .obstacle_distance import NO_OBSTACLE, ClosestPoint, ObstacleSet
from .whole_body import LinkClearance, body_distance, clearance_task, joint_limit_tasks, link_clearances

DIRECTIONAL_FRAME = "end_effector"
DEFAULT_CAPS = ("cap_head", "cap_base", "cap_tail")


class GoalRejected(ValueError):
    """The goal cannot be accepted; the message says why."""


@dataclass(frozen=True)
class CapParams:
    """One CAP's CA task: frame name, R_o,i (m) and K_CA,i (1/s)."""
    name: str
    r_o: float = 1.0
    k_ca: float = 1.0


CA_METHODS = ("caps", "whole_body")


@dataclass(frozen=True)
class WholeBodyParams:
    """``ca_method: whole_body`` (:mod:`usm_guidance.whole_body`)."""
    d_min: float = 0.15                 # m, minimum link-capsule clearance (skin to surface)
    k_clearance: float = 1.0            # 1/s, gain K of the clearance set tasks
    influence: float = 1.5              # m, links farther than this from a part get no task
    joint_margin: float = 0.05          # rad, joint-limit set tasks keep this inside the limits
    k_joint_limit: float = 2.0          # 1/s
    posture_gain: float = 0.2           # 1/s, lowest task: joints back to straight
    k_follow_joints: float = 2.0        # 1/s, path following: gain towards the guidance's joints
    follow_acceleration: float = 0.5    # m/s^2 and rad/s^2, path following: limit on the twist's change
    deadlock: DeadlockParams = DeadlockParams()


@dataclass(frozen=True)
class CaParams:
    caps: tuple[CapParams, ...] = tuple(CapParams(n) for n in DEFAULT_CAPS)
    method: str = "caps"                # CA_METHODS: the thesis's CAPs, or the whole body
    k_dir: float = 1.0                  # 1/s, directional task gain K_dir
    max_linear_speed: float = 0.4       # m/s, cap of the directional rate and of ||v_b||
    max_angular_speed: float = 0.5      # rad/s, cap of ||w_b||
    goal_tolerance: float = 0.2         # m, end-effector to goal
    goal_clearance: float = 1.0         # m, a goal closer than this to an obstacle is rejected
    ca_per_part: bool = False           # one CA task per CAP and obstacle part (see module doc)
    whole_body: WholeBodyParams = WholeBodyParams()

    def __post_init__(self) -> None:
        if self.method not in CA_METHODS:
            raise ValueError(f"ca_method must be one of {', '.join(CA_METHODS)}, got {self.method!r}")


class ObstacleClearanceTask:
    """CA task tau_CA,i: PositionNormTask from the CAP to p_o with desired norm R_o (eqs. 4.16-4.18).

    Outside the obstacle it is exactly that task.  Inside (signed distance
    d <= 0, p_o the surface point where the CAP leaves most quickly) sigma is
    the signed distance d and its gradient the outward normal, minus the
    position-norm gradient, so the error R_o - d > R_o still pushes outwards.
    """

    def __init__(self, frame: str, closest: ClosestPoint, r_o: float, gain: float) -> None:
        self.frame = frame
        self.closest = closest
        self.r_o = r_o
        self._norm = PositionNormTask(frame, closest.point_on_obstacle, r_o, gain)

    def terms(self, kin: UsmKinematics, columns: np.ndarray) -> TaskTerms:
        t = self._norm.terms(kin, columns)
        if self.closest.distance > 0.0:
            return t
        return TaskTerms(-t.jacobian, np.array([self.r_o - self.closest.distance]),
                         t.feedforward, t.gain)


@dataclass(frozen=True)
class CapState:
    """One CAP at one tick: its clearance and whether its CA task is active."""
    distance: float                # m, signed distance to the closest obstacle
    position: np.ndarray           # CAP in world
    closest_point: np.ndarray      # closest obstacle surface point in world (NaN: no obstacles)
    active: bool


@dataclass(frozen=True)
class CaCommand:
    """The planner's output for one tick."""
    twist: np.ndarray              # (6,) base twist reference [v_b, w_b], base_link
    q_ref: np.ndarray              # (n,) joint position references, canonical order
    qdot_ref: np.ndarray           # (n,) joint velocity references
    caps: dict[str, CapState] = field(default_factory=dict)
    distance_to_goal: float = math.nan
    goal_reached: bool = False
    speed_scale: float = 1.0       # the common factor s applied to zeta
    body_distance: float = math.inf  # m, smallest link-capsule clearance (whole_body)
    frozen: tuple[str, ...] = ()   # set-based tasks frozen this tick (whole_body)
    deadlocks: int = 0             # deadlocks detected so far (whole_body)
    escapes: int = 0               # detours completed so far (whole_body)
    target: np.ndarray | None = None  # what the directional task drives to: a sub-goal or the goal

    @property
    def active_tasks(self) -> list[str]:
        """Names of the CAPs whose CA task is active, in priority order; with
        ``whole_body``, the frozen set-based tasks."""
        return [name for name, state in self.caps.items() if state.active] + list(self.frozen)


def speed_scale(zeta: np.ndarray, max_linear: float, max_angular: float,
                joint_limits: np.ndarray) -> float:
    """The largest s in (0, 1] with ||s v_b|| <= max_linear, ||s w_b|| <= max_angular,
    |s qdot_k| <= joint_limits[k]."""
    ratios = [1.0]
    v, w, qdot = np.linalg.norm(zeta[:3]), np.linalg.norm(zeta[3:6]), np.abs(zeta[6:])
    if v > max_linear:
        ratios.append(max_linear / v)
    if w > max_angular:
        ratios.append(max_angular / w)
    over = qdot > joint_limits
    if np.any(over):
        ratios.append(float(np.min(joint_limits[over] / qdot[over])))
    return min(ratios)


class CaPlanner:
    """Collision-avoidance planner state: goal, obstacles, active set, joint references."""

    def __init__(self, kin: UsmKinematics, params: CaParams,
                 obstacles: ObstacleSet | None = None) -> None:
        for cap in params.caps:
            kin.frame_id(cap.name)                 # KeyError for an unknown frame
        self.kin, self.params = kin, params
        self.obstacles = obstacles if obstacles is not None else ObstacleSet([])
        self.chains = {cap.name: chain_of_frame(kin, cap.name) for cap in params.caps}
        self.goal: np.ndarray | None = None
        self.active: dict[str, bool] = {}
        self.q_ref: np.ndarray | None = None
        # whole_body: simulated time, the deadlock monitor and the detour being followed
        self.time = 0.0
        self.monitor = ProgressMonitor(params.whole_body.deadlock)
        self.detour: list[np.ndarray] = []
        self.deadlocks = 0
        self.escapes = 0
        self._last_twist: np.ndarray | None = None    # path following: the last twist sent

    # -- inputs --------------------------------------------------------------------
    def goal_problem(self, goal: np.ndarray, obstacles: ObstacleSet | None = None) -> str | None:
        """Why ``goal`` cannot be accepted against ``obstacles`` (default: the current ones), or None."""
        g = np.asarray(goal, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            return f"goal must be 3 finite numbers, got {np.asarray(goal).tolist()}"
        if np.any(np.abs(g) > MAX_COORDINATE):
            return f"goal {g.tolist()} is outside +-{MAX_COORDINATE:g} m"
        obstacles = self.obstacles if obstacles is None else obstacles
        closest = obstacles.closest(g)
        if closest.distance <= 0.0:
            return (f"goal {g.round(3).tolist()} is inside obstacle {closest.obstacle_index} "
                    f"({-closest.distance:.3f} m deep)")
        if closest.distance < self.params.goal_clearance:
            return (f"goal {g.round(3).tolist()} is {closest.distance:.3f} m from obstacle "
                    f"{closest.obstacle_index}, closer than R_o = {self.params.goal_clearance:.3f} m")
        return None

    def set_goal(self, goal: np.ndarray) -> None:
        """Accept ``goal`` (world) or raise :class:`GoalRejected`; a rejected goal leaves the old one."""
        problem = self.goal_problem(goal)
        if problem is not None:
            raise GoalRejected(problem)
        self.goal = np.asarray(goal, dtype=float).reshape(3).copy()
        self._forget_detour()

    def clear_goal(self) -> None:
        self.goal = None
        self._forget_detour()

    def _forget_detour(self) -> None:
        self.detour = []
        self.monitor.reset()

    def set_obstacles(self, obstacles: ObstacleSet) -> None:
        """New obstacles; a goal that is no longer valid among them is dropped (GoalRejected)."""
        problem = None if self.goal is None else self.goal_problem(self.goal, obstacles)
        self.obstacles = obstacles
        self.active = {}
        self._forget_detour()
        if problem is not None:
            self.goal = None
            raise GoalRejected(f"goal dropped with the new obstacles: {problem}")

    # -- one control tick ----------------------------------------------------------
    def _at_state(self, base_position: np.ndarray, quat_xyzw: np.ndarray,
                  q_measured: np.ndarray) -> None:
        """Kinematics at the measured base pose and q_ref (the measured joints on the first
        tick, clamped to the limits)."""
        if self.q_ref is None:
            self.q_ref = np.clip(np.asarray(q_measured, dtype=float), self.kin.lower,
                                 self.kin.upper)
        self.kin.update(base_position, quat_xyzw, self.q_ref)

    def step(self, base_position: np.ndarray, quat_xyzw: np.ndarray, q_measured: np.ndarray,
             dt: float) -> CaCommand:
        """Plan one tick of ``dt`` s from the measured base pose and joints (canonical order)."""
        kin, p = self.kin, self.params
        self._at_state(base_position, quat_xyzw, q_measured)

        # candidates per CAP: the closest obstacle point (thesis), or one per obstacle part
        candidates: dict[str, list[tuple[str, ClosestPoint]]] = {}
        for cap in p.caps:
            at = kin.position(cap.name)
            if p.ca_per_part:
                candidates[cap.name] = [(f"{cap.name}/{j}", c)
                                        for j, c in enumerate(self.obstacles.closest_parts(at))]
            else:
                candidates[cap.name] = [(cap.name, self.obstacles.closest(at))]
        closest = {name: min((c for _, c in cands), key=lambda c: c.distance, default=NO_OBSTACLE)
                   for name, cands in candidates.items()}
        hold = CaCommand(np.zeros(6), self.q_ref.copy(), np.zeros(kin.n_joints))
        if self.goal is None:
            return self._with_caps(hold, closest, math.nan, False, 1.0)

        distance_to_goal = float(np.linalg.norm(kin.position(DIRECTIONAL_FRAME) - self.goal))
        if p.method == "whole_body":
            return self._step_whole_body(closest, distance_to_goal, dt)
        observations = {key: CapObservation(c.distance, kin.position(cap.name),
                                            c.point_on_obstacle, cap.r_o)
                        for cap in p.caps for key, c in candidates[cap.name]}
        self.active = update_active_set(self.active, observations, self.goal)
        if distance_to_goal <= p.goal_tolerance:
            return self._with_caps(hold, closest, distance_to_goal, True, 1.0)

        front, rear = [], []
        for cap in p.caps:
            active = sorted((c for key, c in candidates[cap.name] if self.active[key]),
                            key=lambda c: c.distance)
            for c in active:
                task = ObstacleClearanceTask(cap.name, c, cap.r_o, cap.k_ca)
                (front if self.chains[cap.name] == "front" else rear).append(task)
        k_dir = min(p.k_dir, p.max_linear_speed / distance_to_goal)
        front.append(PositionNormTask(DIRECTIONAL_FRAME, self.goal, 0.0, k_dir))
        zeta = solve_split(kin, front, rear, with_base=True)

        s = speed_scale(zeta, p.max_linear_speed, p.max_angular_speed, kin.velocity_limit)
        zeta = s * zeta
        self.q_ref, qdot = integrate_joint_reference(self.q_ref, zeta[6:], dt, kin.lower, kin.upper)
        return self._with_caps(CaCommand(zeta[:6].copy(), self.q_ref.copy(), qdot),
                               closest, distance_to_goal, False, s)

    def _step_whole_body(self, closest: dict[str, ClosestPoint], distance_to_goal: float,
                         dt: float) -> CaCommand:
        """Set-based whole-body clearance and joint limits above the directional task and a
        posture task (:mod:`usm_guidance.whole_body`), with deadlock escape
        (:mod:`usm_guidance.deadlock`)."""
        kin, p, wb = self.kin, self.params, self.params.whole_body
        self.time += dt
        pairs = link_clearances(kin, self.obstacles)
        body = body_distance(pairs)
        if distance_to_goal <= p.goal_tolerance:
            self._forget_detour()
            return self._with_caps(CaCommand(np.zeros(6), self.q_ref.copy(), np.zeros(kin.n_joints),
                                             body_distance=body), closest, distance_to_goal, True, 1.0)
        ee = kin.position(DIRECTIONAL_FRAME)
        while self.detour and np.linalg.norm(ee - self.detour[0]) <= wb.deadlock.waypoint_tolerance:
            self.detour.pop(0)
            if not self.detour:
                self.escapes += 1
                self.monitor.reset()
        target = self.detour[0] if self.detour else self.goal
        to_target = float(np.linalg.norm(ee - target))

        columns = np.arange(6 + kin.n_joints)
        sets = self._set_tasks(pairs)
        k_dir = min(p.k_dir, p.max_linear_speed / max(to_target, 1e-9))
        equality = [PositionNormTask(DIRECTIONAL_FRAME, target, 0.0, k_dir).terms(kin, columns),
                    JointTask(kin.joint_names, np.zeros(kin.n_joints), wb.posture_gain
                              ).terms(kin, columns)]
        solution = solve_set_based(sets, equality, len(columns))
        frozen = tuple(sets[i].name for i, _ in solution.frozen)

        clearance_frozen = any(not name.startswith("joint_") for name in frozen)
        if self.monitor.update(self.time, to_target, clearance_frozen):
            self.deadlocks += 1
            path = plan_detour(self.obstacles, ee, self.goal, wb.deadlock)
            self.detour = path[:-1] if path else []

        zeta = solution.zeta
        s = speed_scale(zeta, p.max_linear_speed, p.max_angular_speed, kin.velocity_limit)
        zeta = s * zeta
        self.q_ref, qdot = integrate_joint_reference(self.q_ref, zeta[6:], dt, kin.lower, kin.upper)
        cmd = CaCommand(zeta[:6].copy(), self.q_ref.copy(), qdot, body_distance=body,
                        frozen=frozen, deadlocks=self.deadlocks, escapes=self.escapes,
                        target=target.copy())
        return self._with_caps(cmd, closest, distance_to_goal, False, s)

    def _set_tasks(self, pairs: list[LinkClearance]) -> list[SetTask]:
        """Clearance of every link within ``influence`` of an obstacle part (of ``pairs``,
        all link-part pairs) and the joint limits, at the current state."""
        kin, wb = self.kin, self.params.whole_body
        sets = [clearance_task(kin, c, wb.d_min, wb.k_clearance)
                for c in pairs if c.closest.distance < wb.influence]
        return sets + joint_limit_tasks(kin, self.q_ref, wb.joint_margin, wb.k_joint_limit)

    def follow(self, base_position: np.ndarray, quat_xyzw: np.ndarray, q_measured: np.ndarray,
               twist: np.ndarray, q_nominal: np.ndarray, qdot_nominal: np.ndarray,
               dt: float) -> CaCommand:
        """Path following among obstacles: the whole-body filter of the guidance's commands.

        The set tasks of ``whole_body`` (clearance of every link, joint limits) sit above
        two tasks that carry the guidance's commands: the base twist task zeta_b =
        ``twist`` (the WLOS reference, base_link; pure feed-forward, J = [I_6 0]) and the
        joint task q -> ``q_nominal`` with feed-forward ``qdot_nominal`` (the configuration
        controller's references) and gain ``k_follow_joints``. With no set task frozen
        both are met exactly, so the commands pass through; when a link would come
        closer than d_min the base and the joints give way in the null space of the
        clearance, and the WLOS guidance steers the base back to the path after it.
        The speed caps are the larger of ``max_*_speed`` and the guidance's own. The
        twist then changes by at most ``follow_acceleration`` dt per tick (each component):
        a task frozen or released steps the solution, and a step of the reference is what
        the dynamic controller turns into full thrust (issue 18's chatter).
        """
        kin, p = self.kin, self.params
        self._at_state(base_position, quat_xyzw, q_measured)
        self.time += dt
        columns = np.arange(6 + kin.n_joints)
        base = TaskTerms(np.eye(6, len(columns)), np.zeros(6), np.asarray(twist, float), np.eye(6))
        joints = JointTask(kin.joint_names, q_nominal, p.whole_body.k_follow_joints,
                           qdot_nominal).terms(kin, columns)
        pairs = link_clearances(kin, self.obstacles)
        sets = self._set_tasks(pairs)
        solution = solve_set_based(sets, [base, joints], len(columns))
        frozen = tuple(sets[i].name for i, _ in solution.frozen)
        zeta = solution.zeta
        s = speed_scale(zeta, max(p.max_linear_speed, float(np.linalg.norm(twist[:3]))),
                        max(p.max_angular_speed, float(np.linalg.norm(twist[3:]))),
                        kin.velocity_limit)
        zeta = s * zeta
        if self._last_twist is not None:
            zeta[:6] = rate_limited(zeta[:6], self._last_twist, p.whole_body.follow_acceleration, dt)
        self._last_twist = zeta[:6].copy()
        self.q_ref, qdot = integrate_joint_reference(self.q_ref, zeta[6:], dt, kin.lower, kin.upper)
        closest = {cap.name: self.obstacles.closest(kin.position(cap.name)) for cap in p.caps}
        cmd = CaCommand(zeta[:6].copy(), self.q_ref.copy(), qdot,
                        body_distance=body_distance(pairs),
                        frozen=frozen)
        return self._with_caps(cmd, closest, math.nan, False, s)

    def _with_caps(self, cmd: CaCommand, closest: dict[str, ClosestPoint], distance_to_goal: float,
                   reached: bool, scale: float) -> CaCommand:
        caps = {cap.name: CapState(closest[cap.name].distance, self.kin.position(cap.name),
                                   closest[cap.name].point_on_obstacle,
                                   any(on for key, on in self.active.items()
                                       if key == cap.name or key.startswith(cap.name + "/")))
                for cap in self.params.caps}
        return dataclasses.replace(cmd, caps=caps, distance_to_goal=distance_to_goal,
                                   goal_reached=reached, speed_scale=scale,
                                   deadlocks=self.deadlocks, escapes=self.escapes)
