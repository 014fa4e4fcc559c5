"""The run as a Foxglove 3D scene: robot links, obstacles, path, goal and thrust arrows.

Everything is in ``world`` (z up), as ``foxglove.messages`` scene entities:

* ``robot``: one cylinder per link collision cylinder of the URDF
  (:func:`usm_motion_control.urdf_geometry.link_cylinders`), placed with the
  link poses of :class:`usm_motion_control.kinematics.UsmKinematics`;
* ``thrust``: per thruster an arrow along its frame's x axis, 0.02 m per N
  (the bag's ``/usm/thrust_markers`` use the same scale), pointing backwards
  for negative thrust;
* ``obstacles``: cylinders, cubes and spheres of the scenario's primitives;
* ``path``: the accepted path as a line strip, ``goal``: a sphere.

No rclpy: the node ``usm_foxglove`` feeds it from topics.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from foxglove import messages as fg
from scipy.spatial.transform import Rotation

from usm_motion_control.kinematics import UsmKinematics
from usm_motion_control.tf_bag import THRUST_SCALE
from usm_motion_control.urdf_geometry import link_cylinders
from usm_msgs_py.contract import WORLD_FRAME
from usm_msgs_py.scenario import Obstacle

ROBOT_COLOR = fg.Color(r=0.9, g=0.55, b=0.1, a=1.0)
THRUST_COLOR = fg.Color(r=1.0, g=0.2, b=0.2, a=0.9)
OBSTACLE_COLOR = fg.Color(r=0.5, g=0.5, b=0.6, a=0.5)
PATH_COLOR = fg.Color(r=0.1, g=0.8, b=0.2, a=1.0)
GOAL_COLOR = fg.Color(r=0.9, g=0.1, b=0.1, a=0.9)


def _pose(position: Sequence[float], rotation: np.ndarray | None = None) -> fg.Pose:
    x, y, z, w = (Rotation.from_matrix(rotation).as_quat() if rotation is not None
                  else (0.0, 0.0, 0.0, 1.0))
    px, py, pz = (float(v) for v in position)
    return fg.Pose(position=fg.Vector3(x=px, y=py, z=pz),
                   orientation=fg.Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)))


def _entity(name: str, stamp_ns: int, **primitives) -> fg.SceneEntity:
    return fg.SceneEntity(timestamp=fg.Timestamp(stamp_ns // 10**9, stamp_ns % 10**9),
                          frame_id=WORLD_FRAME, id=name, **primitives)


class RobotScene:
    """The robot's entities for a state, from its URDF and its kinematic model."""

    def __init__(self, kin: UsmKinematics, urdf: str) -> None:
        self.kin = kin
        self.cylinders = link_cylinders(urdf)

    def update(self, stamp_ns: int, position: np.ndarray, quat_xyzw: np.ndarray, q: np.ndarray,
               thrust: np.ndarray | None) -> fg.SceneUpdate:
        kin = self.kin
        kin.update(position, quat_xyzw, q)
        bodies = []
        for c in self.cylinders:
            R, p = kin.pose(c.link)
            bodies.append(fg.CylinderPrimitive(
                pose=_pose(p + R @ c.position, R @ c.rotation),
                size=fg.Vector3(x=2 * c.radius, y=2 * c.radius, z=c.length),
                bottom_scale=1.0, top_scale=1.0, color=ROBOT_COLOR))
        entities = [_entity("robot", stamp_ns, cylinders=bodies)]
        if thrust is not None:
            arrows = []
            for name, f in zip(kin.thruster_names, thrust):
                R, p = kin.pose(name)
                direction = R if f >= 0.0 else R @ np.diag([-1.0, -1.0, 1.0])   # x backwards
                arrows.append(fg.ArrowPrimitive(
                    pose=_pose(p, direction), shaft_length=THRUST_SCALE * abs(float(f)),
                    shaft_diameter=0.02, head_length=0.05, head_diameter=0.04, color=THRUST_COLOR))
            entities.append(_entity("thrust", stamp_ns, arrows=arrows))
        return fg.SceneUpdate(entities=entities)


def obstacles_update(obstacles: Sequence[Obstacle], stamp_ns: int = 0) -> fg.SceneUpdate:
    cylinders, cubes, spheres = [], [], []
    for obstacle in obstacles:
        for part in obstacle.parts:
            R = Rotation.from_euler("xyz", part.rpy).as_matrix()
            if part.type == "cylinder":
                d = 2.0 * part.radius
                cylinders.append(fg.CylinderPrimitive(
                    pose=_pose(part.position, R), size=fg.Vector3(x=d, y=d, z=part.length),
                    bottom_scale=1.0, top_scale=1.0, color=OBSTACLE_COLOR))
            elif part.type == "box":
                sx, sy, sz = part.size
                cubes.append(fg.CubePrimitive(pose=_pose(part.position, R),
                                              size=fg.Vector3(x=sx, y=sy, z=sz),
                                              color=OBSTACLE_COLOR))
            else:
                d = 2.0 * part.radius
                spheres.append(fg.SpherePrimitive(pose=_pose(part.position),
                                                  size=fg.Vector3(x=d, y=d, z=d),
                                                  color=OBSTACLE_COLOR))
    return fg.SceneUpdate(entities=[_entity("obstacles", stamp_ns, cylinders=cylinders,
                                            cubes=cubes, spheres=spheres)])


def path_update(waypoints: np.ndarray | None, goal: np.ndarray | None,
                stamp_ns: int = 0) -> fg.SceneUpdate:
    entities = []
    if waypoints is not None and len(waypoints):
        points = [fg.Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in waypoints]
        entities.append(_entity("path", stamp_ns, lines=[fg.LinePrimitive(
            type=fg.LinePrimitiveLineType.LineStrip, pose=_pose((0.0, 0.0, 0.0)), thickness=0.03,
            points=points, color=PATH_COLOR)]))
    if goal is not None:
        entities.append(_entity("goal", stamp_ns, spheres=[fg.SpherePrimitive(
            pose=_pose(goal), size=fg.Vector3(x=0.25, y=0.25, z=0.25), color=GOAL_COLOR)]))
    return fg.SceneUpdate(entities=entities)
