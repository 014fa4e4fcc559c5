"""Kinematics (usm_motion_control.kinematics) speed, and agreement of the two models.

Figures: time of one ``update`` (forward kinematics + joint Jacobians), of one
geometric Jacobian and of T(q); the worst pinocchio-vs-MuJoCo frame position
and rotation error over random configurations; the condition number of
T(q = 0).
"""
from __future__ import annotations

import pathlib
import sys
import time

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from run import Figure  # noqa: E402

from usm_motion_control.kinematics import UsmKinematics  # noqa: E402
from usm_sim.description import load_description  # noqa: E402
from usm_sim.mjcf import to_mjcf  # noqa: E402
from usm_sim.urdf import to_urdf  # noqa: E402

ITERATIONS = 3000
WARMUP = 100
AGREEMENT_SAMPLES = 200


def _median_us(samples_ns: list[int]) -> float:
    return float(np.median(np.array(samples_ns[WARMUP:]) * 1e-3))


def _timings(kin: UsmKinematics, rng: np.random.Generator) -> list[Figure]:
    states = [(rng.uniform(-10, 10, 3), Rotation.random(random_state=rng).as_quat(),
               rng.uniform(kin.lower, kin.upper)) for _ in range(ITERATIONS)]
    update, jacobian, tcm = [], [], []
    for position, quat, q in states:
        t0 = time.perf_counter_ns()
        kin.update(position, quat, q)
        t1 = time.perf_counter_ns()
        kin.geometric_jacobian("end_effector")
        t2 = time.perf_counter_ns()
        kin.thruster_matrix()
        t3 = time.perf_counter_ns()
        update.append(t1 - t0)
        jacobian.append(t2 - t1)
        tcm.append(t3 - t2)
    return [Figure("kinematics_update_median_us", _median_us(update), "us"),
            Figure("geometric_jacobian_median_us", _median_us(jacobian), "us"),
            Figure("thruster_matrix_median_us", _median_us(tcm), "us")]


def _agreement(desc, kin: UsmKinematics, rng: np.random.Generator) -> list[Figure]:
    model = mujoco.MjModel.from_xml_string(to_mjcf(desc))
    data = mujoco.MjData(model)
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    sites = [model.site(i).name for i in range(model.nsite)]
    adr = model.joint("root").qposadr[0]
    hinge = [model.joint(n).qposadr[0] for n in kin.joint_names]
    worst_p = worst_r = 0.0
    for _ in range(AGREEMENT_SAMPLES):
        position = rng.uniform(-20, 20, 3)
        quat = Rotation.random(random_state=rng).as_quat()
        q = rng.uniform(kin.lower, kin.upper)
        kin.update(position, quat, q)
        data.qpos[adr:adr + 7] = [*position, quat[3], *quat[:3]]
        data.qpos[hinge] = q
        mujoco.mj_kinematics(model, data)
        frames = [(n, data.body(n).xpos, data.body(n).xmat) for n in bodies]
        frames += [(n, data.site(n).xpos, data.site(n).xmat) for n in sites]
        for name, xpos, xmat in frames:
            R, p = kin.pose(name)
            worst_p = max(worst_p, float(np.linalg.norm(p - xpos)))
            worst_r = max(worst_r, float(Rotation.from_matrix(R.T @ xmat.reshape(3, 3)).magnitude()))
    return [Figure("fk_models_max_position_error_m", worst_p, "m"),
            Figure("fk_models_max_rotation_error_rad", worst_r, "rad")]


def measure() -> list[Figure]:
    desc = load_description()
    kin = UsmKinematics(to_urdf(desc))
    rng = np.random.default_rng(1)
    figures = _timings(kin, rng) + _agreement(desc, kin, rng)
    kin.update(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(kin.n_joints))
    condition = float(np.linalg.cond(kin.thruster_matrix()))
    figures.append(Figure("thruster_matrix_condition_straight", condition, ""))
    return figures
