"""usm_motion_control.tf_frames: the flat transform tree composes to the kinematics."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from usm_motion_control.tf_frames import TfFrames, thrust_arrows
from usm_sim.description import load_description
from usm_sim.urdf import to_urdf


@pytest.fixture(scope="module")
def frames() -> TfFrames:
    return TfFrames(to_urdf(load_description()))


def _compose(transforms, child: str) -> tuple[np.ndarray, np.ndarray]:
    """World pose (R, p) of ``child`` composed from the transforms, parent by parent."""
    by_child = {t.child: t for t in transforms}
    R, p = np.eye(3), np.zeros(3)
    chain = []
    while child in by_child:
        chain.append(by_child[child])
        child = by_child[child].parent
    for t in reversed(chain):
        p = p + R @ t.translation
        R = R @ Rotation.from_quat(t.quat_xyzw).as_matrix()
    return R, p


def test_every_frame_composes_to_its_kinematic_pose(frames):
    rng = np.random.default_rng(3)
    kin = frames.kin
    for _ in range(5):
        position = rng.normal(size=3)
        quat = Rotation.random(random_state=rng).as_quat()
        q = rng.uniform(kin.lower, kin.upper)
        transforms = frames.transforms(position, quat, q)
        assert transforms[0].parent == "world" and transforms[0].child == "base_link"
        assert {t.child for t in transforms[1:]} == set(kin.frame_names) - {"base_link"}
        assert all(t.parent == "base_link" for t in transforms[1:])
        for name in ("end_effector", "rear", *kin.thruster_names, *kin.cap_names, "link_0"):
            R, p = _compose(transforms, name)
            R_ref, p_ref = kin.pose(name)
            np.testing.assert_allclose(p, p_ref, atol=1e-9)
            np.testing.assert_allclose(R, R_ref, atol=1e-9)


def test_thrust_arrows_point_along_the_thruster_x_axis():
    arrows = thrust_arrows(["a", "b"], np.array([10.0, -5.0]), 0.02)
    assert [name for name, _ in arrows] == ["a", "b"]
    np.testing.assert_allclose(arrows[0][1], [0.2, 0.0, 0.0])
    np.testing.assert_allclose(arrows[1][1], [-0.1, 0.0, 0.0])
