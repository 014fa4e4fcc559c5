"""``usm_render RUN_DIR|BAG --out FILE.mp4``: a video of a recorded run.

The recorded state (``/usm/odom`` and ``/usm/joint_states``) is put back into
the scenario's MuJoCo world frame by frame (positions only, ``mj_kinematics``:
nothing is simulated again) and drawn with MuJoCo's offscreen renderer
(``MUJOCO_GL=egl``, no display), with the obstacles of the world, the path
(green) or the goal (red), and the base's trail (yellow). The run's own
simulation is not slowed: all of this works from the bag afterwards.

* Source: a run folder (``bag/`` and ``params/usm_sim.yaml``, whose scenario
  gives the world and the robot) or a bag alone (the obstacles of
  ``/usm/obstacles`` and the default robot).
* Frames: simulated times t_k = from + k * speed / fps, k = 0 .. floor((to -
  from) * fps / speed); the state shown is the last one recorded at or before
  t_k.
* Camera: ``follow`` (behind and above the base along its heading, moving with
  it); ``top`` (straight down) and ``side`` (from the side, level), both fixed on
  the middle of the run's extent (trajectory, path, goal) and far enough to see
  all of it.
* Overlay: simulated time, and with obstacles the smallest CAP-obstacle
  distance at that time (:mod:`usm_guidance.obstacle_distance`).
* Encoding: H.264 (libx264, yuv420p) with PyAV. ``--still T --out F.png``
  writes the frame at T as a PNG instead.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")      # before mujoco is imported: headless

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from usm_msgs_py.bag import BagError  # noqa: E402
from usm_msgs_py.cli_types import positive  # noqa: E402
from usm_msgs_py.scenario import Scenario, ScenarioError  # noqa: E402
from usm_msgs_py.stop_watchdog import arm_stop_watchdog  # noqa: E402

from .reader import RunData, read_run  # noqa: E402

CAMERAS = {                       # name -> (distance m, azimuth deg, elevation deg)
    "follow": (4.5, 0.0, -30.0),           # azimuth: the base's yaw
    "top": (7.0, 90.0, -89.9),             # distance: at least; fitted to the run's extent
    "side": (5.0, 90.0, 0.0),
}
TRAIL_SEGMENTS = 300              # at most, drawn as one line strip of the base positions
PATH_RGBA = np.array([0.1, 0.8, 0.2, 0.9], np.float32)
GOAL_RGBA = np.array([0.9, 0.1, 0.1, 0.9], np.float32)
TRAIL_RGBA = np.array([1.0, 0.85, 0.1, 0.9], np.float32)
OBSTACLE_ALPHA = 0.45


class RenderError(ValueError):
    """The source cannot be rendered; the message says why."""


@dataclass(frozen=True)
class VideoOptions:
    camera: str = "follow"
    speed: float = 4.0            # simulated s per wall s of video
    fps: int = 30
    start: float | None = None    # s simulated; None: the first state
    end: float | None = None      # s simulated; None: the last state
    width: int = 640
    height: int = 360


def frame_times(t0: float, t1: float, speed: float, fps: int) -> np.ndarray:
    """t0 + k speed / fps for k = 0 .. floor((t1 - t0) fps / speed) (module docstring)."""
    count = int(math.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    return t0 + np.arange(count) * (speed / fps)


def load_source(source: Path) -> tuple[RunData, Scenario]:
    """The bag's data and a scenario that gives its world (module docstring)."""
    from usm_sim.scenarios import open_scenario
    bag = source / "bag" if (source / "bag").is_dir() else source
    params = source / "params" / "usm_sim.yaml"
    try:
        run = read_run(bag)
    except BagError as exc:
        raise RenderError(str(exc)) from None
    if len(run.odom_t) == 0 or run.joints is None:
        raise RenderError(f"{bag}: no recorded /usm/odom and /usm/joint_states to show")
    if params.is_file():
        try:
            name = yaml.safe_load(params.read_text())["usm_sim"]["ros__parameters"]["scenario"]
            return run, open_scenario(name)
        except (KeyError, TypeError, yaml.YAMLError, ScenarioError) as exc:
            raise RenderError(f"{params}: no usable scenario: {exc}") from None
    return run, Scenario(name=bag.name, mode="path_following", duration=1.0,
                         initial=open_scenario("open_water").initial,
                         obstacles=run.obstacles or ())


class RunRenderer:
    """Draws the recorded run at any simulated time."""

    def __init__(self, run: RunData, scenario: Scenario, options: VideoOptions) -> None:
        from usm_sim.description import description_for_scenario
        from usm_sim.world import build_world, obstacle_geom_name
        if options.camera not in CAMERAS:
            raise RenderError(f"camera: one of {list(CAMERAS)}, got {options.camera!r}")
        self.run, self.options = run, options
        desc = description_for_scenario(scenario)
        self.world = build_world(desc, scenario.obstacles)
        self.model = self.world.model
        for k, obstacle in enumerate(scenario.obstacles):       # see the robot through them
            for j in range(len(obstacle.parts)):
                self.model.geom(obstacle_geom_name(k, j)).rgba[3] = OBSTACLE_ALPHA
        # Software GL (no GPU here): shadows, reflections and multisampling cost 80 % of
        # a frame (100 ms against 21 ms at 640 x 360, measured); they are off.
        self.model.vis.quality.offsamples = 0
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, options.height, options.width)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            self.renderer.scene.flags[flag] = False
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = CAMERAS[options.camera]
        if options.camera != "follow":
            points = [run.base_position] + [np.atleast_2d(x) for x in (run.waypoints, run.goal)
                                            if x is not None]
            points = np.vstack(points)
            low, high = points.min(axis=0), points.max(axis=0)
            self.camera.lookat[:] = (low + high) / 2.0
            fov = math.radians(float(self.model.vis.global_.fovy))
            # the largest extent fits the picture's height (fovy), so it fits either way
            self.camera.distance = max(self.camera.distance, 1.0 + 1.15 * float(np.max(high - low))
                                       / (2.0 * math.tan(fov / 2.0)))
        names = run.joints.names
        self._joint_cols = [names.index(n) for n in desc.joint_names]
        self._distances = None
        if scenario.obstacles and run.urdf:
            self._distances = _CapDistances(run.urdf, scenario.obstacles)

    def _state_index(self, t: float) -> int:
        return max(int(np.searchsorted(self.run.odom_t, t + 1e-9, side="right")) - 1, 0)

    def frame(self, t: float) -> np.ndarray:
        """The picture (height x width x 3, uint8) at simulated time ``t``."""
        k, q = self.scene_at(t)
        image = self.renderer.render()
        text = f"t = {t:6.1f} s"
        if self._distances is not None:
            closest = self._distances.at(self.run.base_position[k], self.run.base_quat[k], q)
            text += f"   closest CAP {closest:.2f} m"
        picture = Image.fromarray(image)
        ImageDraw.Draw(picture).text((10, 8), text, fill=(255, 255, 255))
        return np.asarray(picture)

    def scene_at(self, t: float, decorate: bool = True) -> tuple[int, np.ndarray]:
        """Pose the model as recorded at ``t`` and build the scene to render (with the
        path, goal and trail unless not ``decorate``: they are no model objects, which
        segmentation rendering needs); the index of the odometry sample shown and its
        joint angles."""
        run, w, d = self.run, self.world, self.data
        k = self._state_index(t)
        j = max(int(np.searchsorted(run.joints.t, run.odom_t[k] + 1e-9, side="right")) - 1, 0)
        x, y, z, qw = run.base_quat[k]
        a = w.root_qpos_adr
        d.qpos[a:a + 3] = run.base_position[k]
        d.qpos[a + 3:a + 7] = [qw, x, y, z]
        q = run.joints.values[j][self._joint_cols]
        d.qpos[w.joint_qpos_adr] = q
        mujoco.mj_kinematics(self.model, d)
        if self.options.camera == "follow":           # from behind the base's heading
            self.camera.lookat[:] = run.base_position[k]
            self.camera.azimuth = math.degrees(Rotation.from_quat(run.base_quat[k])
                                               .as_euler("ZYX")[0])
        self.renderer.update_scene(d, self.camera)
        if decorate:
            self._decorate(k)
        return k, q

    def _decorate(self, k: int) -> None:
        scene, run = self.renderer.scene, self.run
        if run.waypoints is not None:
            for a, b in zip(run.waypoints[:-1], run.waypoints[1:]):
                _connector(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.02, a, b, PATH_RGBA)
        if run.goal is not None:
            _sphere(scene, run.goal, 0.12, GOAL_RGBA)
        trail = run.base_position[:k + 1]
        step = max(1, len(trail) // TRAIL_SEGMENTS)
        trail = np.vstack([trail[::step], trail[-1:]])
        for a, b in zip(trail[:-1], trail[1:]):
            if np.any(a != b):
                _connector(scene, mujoco.mjtGeom.mjGEOM_LINE, 3.0, a, b, TRAIL_RGBA)

    def close(self) -> None:
        self.renderer.close()


class _CapDistances:
    """Smallest CAP-obstacle distance of a state (the CA planner's sigma, eq. 4.16)."""

    def __init__(self, urdf: str, obstacles) -> None:
        from usm_guidance.obstacle_distance import ObstacleSet
        from usm_motion_control.kinematics import UsmKinematics
        self.kin, self.obstacles = UsmKinematics(urdf), ObstacleSet(obstacles)

    def at(self, position: np.ndarray, quat: np.ndarray, q: np.ndarray) -> float:
        self.kin.update(position, quat, q)
        return min(self.obstacles.closest(self.kin.position(c)).distance for c in self.kin.cap_names)


def _add(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    scene.ngeom += 1
    return scene.geoms[scene.ngeom - 1]


def _connector(scene, kind, width: float, a, b, rgba) -> None:
    geom = _add(scene)
    if geom is not None:
        mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(geom, kind, width, np.asarray(a, float), np.asarray(b, float))


def _sphere(scene, centre, radius: float, rgba) -> None:
    geom = _add(scene)
    if geom is not None:
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0.0, 0.0]),
                            np.asarray(centre, float), np.eye(3).ravel(), rgba)


def render_video(source: Path, out: Path, options: VideoOptions = VideoOptions(),
                 progress=print) -> int:
    """Write the video of ``source`` to ``out`` (MP4, H.264); returns the frame count."""
    import av
    run, scenario = load_source(source)
    t0 = run.odom_t[0] if options.start is None else options.start
    t1 = run.odom_t[-1] if options.end is None else options.end
    if not t1 > t0:
        raise RenderError(f"--from {t0:g} s must be before --to {t1:g} s (the run has "
                          f"{run.odom_t[0]:g} .. {run.odom_t[-1]:g} s)")
    times = frame_times(float(t0), float(t1), options.speed, options.fps)
    renderer = RunRenderer(run, scenario, options)
    container = av.open(str(out), mode="w")
    try:
        stream = container.add_stream("libx264", rate=options.fps)
        stream.width, stream.height, stream.pix_fmt = options.width, options.height, "yuv420p"
        stream.options = {"crf": "23", "preset": "veryfast"}
        started, reported = time.monotonic(), 0
        for n, t in enumerate(times, 1):
            frame = av.VideoFrame.from_ndarray(renderer.frame(float(t)), format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
            if n * 10 // len(times) > reported or n == len(times):
                reported = n * 10 // len(times)
                progress(f"render: {n}/{len(times)} frames (t = {t:.1f} s), "
                         f"{time.monotonic() - started:.1f} s wall")
        for packet in stream.encode():
            container.mux(packet)
    finally:
        container.close()
        renderer.close()
    return len(times)


def render_still(source: Path, out: Path, t: float | None, options: VideoOptions) -> None:
    """The frame at simulated time ``t`` (None: the last state) as a PNG."""
    run, scenario = load_source(source)
    renderer = RunRenderer(run, scenario, options)
    try:
        Image.fromarray(renderer.frame(float(run.odom_t[-1] if t is None else t))).save(out)
    finally:
        renderer.close()


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    if not (16 <= w <= 1280 and 16 <= h <= 720 and w % 2 == 0 and h % 2 == 0):
        raise argparse.ArgumentTypeError(f"even sizes up to 1280x720, got {text!r}")
    return w, h



def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="render.sh", description=__doc__.split("\n\n")[0])
    p.add_argument("source", type=Path, help="run folder (with bag/ and params/) or a bag")
    p.add_argument("--out", type=Path, required=True, help="video file (.mp4), or .png with --still")
    p.add_argument("--camera", choices=sorted(CAMERAS), default="follow")
    p.add_argument("--speed", type=positive, default=4.0, help="simulated s per video s (4)")
    p.add_argument("--fps", type=int, choices=range(1, 121), metavar="FPS", default=30)
    p.add_argument("--from", dest="start", type=float, default=None, help="first time shown, s")
    p.add_argument("--to", dest="end", type=float, default=None, help="last time shown, s")
    p.add_argument("--size", type=_size, default=(640, 360), help="WIDTHxHEIGHT (640x360)")
    p.add_argument("--still", type=float, nargs="?", const=-1.0, default=None, metavar="T",
                   help="write the frame at T s (default: the last state) as a PNG instead")
    args = p.parse_args(argv)
    arm_stop_watchdog(1.5, "render.sh")
    options = VideoOptions(args.camera, args.speed, args.fps, args.start, args.end, *args.size)
    if not args.source.exists():
        print(f"render: {args.source}: no such run folder or bag", file=sys.stderr)
        return 2
    if not args.out.parent.is_dir():
        print(f"render: {args.out.parent}: no such folder", file=sys.stderr)
        return 2
    try:
        if args.still is not None:
            render_still(args.source, args.out, None if args.still < 0 else args.still, options)
            print(f"render: wrote {args.out}")
            return 0
        started = time.monotonic()
        count = render_video(args.source, args.out, options)
    except RenderError as exc:
        print(f"render: {exc}", file=sys.stderr)
        return 2
    print(f"render: wrote {args.out} ({count} frames at {args.fps} fps, {args.speed:g}x, "
          f"{time.monotonic() - started:.1f} s)")
    return 0
