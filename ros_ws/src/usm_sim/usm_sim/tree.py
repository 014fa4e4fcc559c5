"""The kinematic tree of a description, rooted at the base link.

Both model generators (:mod:`usm_sim.urdf`, :mod:`usm_sim.mjcf`) walk this one
tree, so the two models agree by construction. With the base in the centre
link (section 4.1) the tree has two chains: the front chain base -> head and
the rear chain base -> tail. In the rear chain the parent of joint i is link
i and the child link i-1, so the joint axis is negated there to keep the
convention of :mod:`usm_sim.description` (q_i turns link i relative to link
i-1 about +axis).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description import END_EFFECTOR_FRAME, REAR_FRAME, RobotDescription, joint_name, link_name

_AXES = {"y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


@dataclass(frozen=True)
class TreeLink:
    """One link below the base, as seen from its parent in the tree."""
    index: int                  # link index i
    name: str
    parent: str                 # parent link name
    joint_index: int            # joint j connecting parent and this link
    joint: str
    joint_origin: np.ndarray    # joint centre in the parent link frame, m
    axis: np.ndarray            # unit axis in the parent frame for +q
    com_in_joint: np.ndarray    # this link's COM in the joint frame, m


@dataclass(frozen=True)
class FixedFrame:
    """A frame rigidly attached to a link: thruster, CAP, tip or joint frame."""
    name: str
    link: str
    position: np.ndarray        # in the link frame, m
    rpy: np.ndarray             # roll-pitch-yaw (extrinsic xyz) in the link frame, rad


def tree_links(desc: RobotDescription) -> list[TreeLink]:
    """Links below the base in depth-first order: front chain, then rear chain."""
    lengths, b = desc.link_lengths, desc.base_link
    out: list[TreeLink] = []
    for i in range(b + 1, desc.n_links):           # front: parent i-1, child i
        out.append(TreeLink(
            index=i, name=link_name(i), parent=link_name(i - 1),
            joint_index=i, joint=joint_name(i),
            joint_origin=np.array([0.5 * lengths[i - 1], 0.0, 0.0]),
            axis=_AXES[desc.joints[i - 1].axis].copy(),
            com_in_joint=np.array([0.5 * lengths[i], 0.0, 0.0])))
    for i in range(b, 0, -1):                      # rear: parent i, child i-1
        out.append(TreeLink(
            index=i - 1, name=link_name(i - 1), parent=link_name(i),
            joint_index=i, joint=joint_name(i),
            joint_origin=np.array([-0.5 * lengths[i], 0.0, 0.0]),
            axis=-_AXES[desc.joints[i - 1].axis],
            com_in_joint=np.array([-0.5 * lengths[i - 1], 0.0, 0.0])))
    return out


def fixed_frames(desc: RobotDescription) -> list[FixedFrame]:
    """The tip, thruster and CAP frames.

    Not included: ``base_link`` (the root, coincident with the base link's
    frame) and the joint frames ``joint_i_frame`` (at the joint centre, moving
    with the child link: at ``-com_in_joint`` in the child's frame), which
    each generator places itself.
    """
    zero = np.zeros(3)
    lengths, n = desc.link_lengths, desc.n_links
    frames = [
        FixedFrame(END_EFFECTOR_FRAME, link_name(n - 1),
                   np.array([0.5 * lengths[-1], 0.0, 0.0]), zero.copy()),
        FixedFrame(REAR_FRAME, link_name(0), np.array([-0.5 * lengths[0], 0.0, 0.0]), zero.copy()),
    ]
    frames += [FixedFrame(t.name, link_name(t.link), np.array(t.position), np.array(t.rpy))
               for t in desc.thrusters]
    frames += [FixedFrame(c.name, link_name(c.link), np.array(c.position), zero.copy())
               for c in desc.caps]
    return frames
