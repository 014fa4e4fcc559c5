"""Speed of the task-priority IK and the thrust allocation on the default robot.

srmtp_{1,3,5}_tasks_{median,p99}_us: one SRMTP solve (eq. 3.5) over the full
zeta (14 columns), Jacobians included: ``UsmKinematics.update`` (forward
kinematics + joint Jacobians), every task's ``terms`` (frame Jacobians,
errors) and ``srmtp.solve``; a new random configuration every iteration.
Tasks: 1 = end-effector position; 3 = + rear position + base-CAP position
norm; 5 = + head-CAP position norm + joint task on all 8 joints.

set_based_10_tasks_{median,p99}_us: one set-based solve
(``usm_motion_control.set_based``, Moe et al. 2016) with 10 inequality tasks in
the problem, as the whole-body CA planner builds them: 10 link-point clearance
rows (n^T J_p at random points of random links, random normals n) 1 cm above
d_min, above an end-effector position task and a posture task; Jacobians
included; set_based_10_tasks_frozen_mean: how many of the 10 it froze on
average.

allocation_median_us: one allocation as the node does it per tick (T(q) from
the kinematics + ``box_allocation``) for random achievable wrenches within
the min-norm limits; allocation_saturated_median_us: the same for wrenches
that need redistribution or are not achievable (BVLS path).
"""
from __future__ import annotations

import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from run import Figure  # noqa: E402

from usm_motion_control import srmtp  # noqa: E402
from usm_motion_control.allocation import box_allocation  # noqa: E402
from usm_motion_control.kinematics import UsmKinematics  # noqa: E402
from usm_motion_control.set_based import SetTask, solve_set_based  # noqa: E402
from usm_motion_control.tasks import JointTask, PositionNormTask, PositionTask  # noqa: E402
from usm_sim.description import default_description_path, load_description  # noqa: E402
from usm_sim.urdf import to_urdf  # noqa: E402

ITERATIONS = 3000
WARMUP = 200


def _tasks(n: int) -> list:
    all_tasks = [PositionTask("end_effector", [1.2, 0.4, 0.2], 0.5),
                 PositionTask("rear", [-1.3, -0.3, 0.1], 0.5),
                 PositionNormTask("cap_base", [0.5, 0.8, 0.0], 1.0, 1.0),
                 PositionNormTask("cap_head", [2.0, 0.0, 0.0], 0.0, 1.0),
                 JointTask([f"joint_{i}" for i in range(1, 9)], np.zeros(8), 0.2)]
    return all_tasks[:n]


def _stats(samples_ns: list[int]) -> tuple[float, float]:
    us = np.array(samples_ns[WARMUP:]) * 1e-3
    return float(np.median(us)), float(np.percentile(us, 99))


def measure() -> list[Figure]:
    kin = UsmKinematics(to_urdf(load_description(default_description_path())))
    rng = np.random.default_rng(0)
    configs = rng.uniform(-0.8, 0.8, size=(ITERATIONS, 8))
    quat = np.array([0.0, 0.0, 0.0, 1.0])
    position = np.zeros(3)
    columns = np.arange(6 + kin.n_joints)
    figures: list[Figure] = []
    for n in (1, 3, 5):
        tasks = _tasks(n)
        samples = []
        for q in configs:
            t0 = time.perf_counter_ns()
            kin.update(position, quat, q)
            srmtp.solve([t.terms(kin, columns) for t in tasks], len(columns))
            samples.append(time.perf_counter_ns() - t0)
        median, p99 = _stats(samples)
        figures += [Figure(f"srmtp_{n}_tasks_median_us", median, "us"),
                    Figure(f"srmtp_{n}_tasks_p99_us", p99, "us")]
    figures += _set_based(kin, configs, rng)
    for name, scale in (("allocation_median_us", 10.0), ("allocation_saturated_median_us", 60.0)):
        samples = []
        for q in configs[:1000]:
            tau = rng.normal(size=6) * scale * np.array([1, 1, 1, 0.05, 1, 1])
            t0 = time.perf_counter_ns()
            kin.update(position, quat, q)
            box_allocation(kin.thruster_matrix(), tau, kin.max_thrust)
            samples.append(time.perf_counter_ns() - t0)
        figures.append(Figure(name, _stats(samples)[0], "us"))
    return figures


def _set_based(kin: UsmKinematics, configs: np.ndarray, rng: np.random.Generator) -> list[Figure]:
    columns = np.arange(6 + kin.n_joints)
    links = [c.link for c in kin.link_cylinders]
    goal = PositionTask("end_effector", [1.2, 0.4, 0.2], 0.5)
    posture = JointTask(kin.joint_names, np.zeros(kin.n_joints), 0.2)
    samples, frozen = [], []
    for q in configs:
        picks = rng.choice(len(links), size=10)
        normals = rng.normal(size=(10, 3))
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        t0 = time.perf_counter_ns()
        kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), q)
        sets = [SetTask(n @ kin.point_jacobian(links[k], kin.position(links[k])), 0.16,
                        lower=0.15, gain=1.0) for k, n in zip(picks, normals)]
        solution = solve_set_based(sets, [goal.terms(kin, columns), posture.terms(kin, columns)],
                                   len(columns))
        samples.append(time.perf_counter_ns() - t0)
        frozen.append(len(solution.frozen))
    median, p99 = _stats(samples)
    return [Figure("set_based_10_tasks_median_us", median, "us"),
            Figure("set_based_10_tasks_p99_us", p99, "us"),
            Figure("set_based_10_tasks_frozen_mean", float(np.mean(frozen[WARMUP:])), "tasks")]
