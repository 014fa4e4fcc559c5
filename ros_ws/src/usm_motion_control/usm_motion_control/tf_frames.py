"""The robot's frames as a transform tree, for ``/tf`` (what robot_state_publisher does).

The tree is flat under the base: ``world -> base_link`` is the base pose of
the odometry (eq. 2.6's T^I_b), and ``base_link -> F`` for every other frame F
of the URDF (links, joint frames, ``end_effector``, ``rear``, thrusters,
CAPs) is T^b_F = (T^I_b)^-1 T^I_F from :class:`.kinematics.UsmKinematics`, so
any frame composes from two transforms. A thruster pushes along its frame's
x axis (eq. 3.11); :func:`thrust_arrows` draws that.

No rclpy import: the recorder writes these to bags with the rosbags type store.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .kinematics import UsmKinematics

WORLD = "world"
BASE = "base_link"


@dataclass(frozen=True)
class Transform:
    """Pose of ``child`` in ``parent``: translation (3,), quaternion (x, y, z, w)."""
    parent: str
    child: str
    translation: np.ndarray
    quat_xyzw: np.ndarray


class TfFrames:
    """The transforms of one robot state, from its URDF."""

    def __init__(self, urdf: str) -> None:
        self.kin = UsmKinematics(urdf)
        self.children = [f for f in self.kin.frame_names if f != BASE]

    def transforms(self, position: np.ndarray, quat_xyzw: np.ndarray,
                   q: np.ndarray) -> list[Transform]:
        """world -> base_link, then base_link -> every other frame, for the base pose
        (world) and the joint angles (canonical order)."""
        kin = self.kin
        kin.update(position, quat_xyzw, q)
        out = [Transform(WORLD, BASE, np.asarray(position, float).copy(),
                         np.asarray(quat_xyzw, float).copy())]
        R_b, p_b = kin.pose(BASE)
        rotations, translations = [], []
        for frame in self.children:
            R, p = kin.pose(frame)
            rotations.append(R_b.T @ R)
            translations.append(R_b.T @ (p - p_b))
        quats = Rotation.from_matrix(np.array(rotations)).as_quat()
        out += [Transform(BASE, frame, t, qt)
                for frame, t, qt in zip(self.children, translations, quats)]
        return out


def thrust_arrows(thrusters: list[str], thrust: np.ndarray, scale: float
                  ) -> list[tuple[str, np.ndarray]]:
    """Per thruster, (frame, arrow tip in that frame): from the frame origin along its x
    axis, ``scale`` m per N of thrust (negative thrust points backwards)."""
    return [(name, np.array([scale * float(f), 0.0, 0.0])) for name, f in zip(thrusters, thrust)]
