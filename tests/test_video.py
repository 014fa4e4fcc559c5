"""usm_guidance.analysis.video (scripts/render.sh): a video of a real, short CA run."""
from __future__ import annotations

import math
import os
import subprocess

import av
import mujoco
import numpy as np
import pytest
import yaml

from conftest import REPO, VENV_BIN
from usm_guidance.analysis.video import frame_times
from usm_sim.scenarios import scenarios_dir

pytestmark = pytest.mark.integration


def test_frame_times_cover_the_span_at_speed_over_fps():
    t = frame_times(0.0, 10.0, 4.0, 30)
    assert len(t) == math.floor(10.0 * 30 / 4.0) + 1 == 76
    assert t[1] - t[0] == pytest.approx(4.0 / 30) and t[-1] <= 10.0


def _segmentation(run_dir, t: float) -> tuple[np.ndarray, set[str]]:
    """Per pixel, the geom shown at ``t`` (from MuJoCo's segmentation rendering), and the
    names of the obstacle geoms in view."""
    from usm_guidance.analysis.video import RunRenderer, VideoOptions, load_source
    run, scenario = load_source(run_dir)
    renderer = RunRenderer(run, scenario, VideoOptions(camera="side"))
    try:
        renderer.renderer.enable_segmentation_rendering()
        renderer.scene_at(t, decorate=False)
        segments = renderer.renderer.render()
        # (object id, object type) per pixel; geoms only (the decorations are not model geoms)
        ids = np.where(segments[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), segments[..., 0], -1)
        model = renderer.model
        names = {model.geom(int(g)).name for g in np.unique(ids) if g >= 0}
        robot = np.isin(ids, [g for g in range(model.ngeom)
                              if model.geom(g).name.startswith("link_")])
        return robot, {n for n in names if n.startswith("obstacle_")}
    finally:
        renderer.close()


def test_render_a_shipped_ca_run(ros_env, tmp_path):
    data = yaml.safe_load((scenarios_dir() / "single_obstacle_head_only.yaml").read_text())
    data.update(duration=6.0, goal=[3.0, 0.0, -5.0])
    data["obstacles"][0]["position"] = [2.0, 2.0, -5.0]       # in view, 1.7 m from the goal
    scenario = tmp_path / "short_ca.yaml"
    scenario.write_text(yaml.safe_dump(data))
    run = tmp_path / "run"
    done = subprocess.run([str(VENV_BIN / "usm_run_scenario"), str(scenario), "--out", str(run),
                           "--no-analysis"], env=ros_env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    video = tmp_path / "run.mp4"
    env = dict(ros_env, MUJOCO_GL="egl")
    done = subprocess.run([str(REPO / "scripts" / "render.sh"), str(run), "--out", str(video),
                           "--speed", "2", "--fps", "10", "--camera", "side"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    from usm_guidance.analysis.reader import read_run
    recorded = read_run(run / "bag")
    expected = len(frame_times(recorded.odom_t[0], recorded.odom_t[-1], 2.0, 10))
    with av.open(str(video)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) == expected and f"({expected} frames at 10 fps, 2x" in done.stdout
    assert all(f.shape == (360, 640, 3) and f.std() > 5.0 for f in frames)     # not blank
    first, first_obstacles = _segmentation(run, recorded.odom_t[0])
    last, _ = _segmentation(run, recorded.odom_t[-1])
    assert first.any() and last.any()
    overlap = (first & last).sum() / (first | last).sum()
    assert overlap < 0.95                                    # the robot moved in the picture
    assert first_obstacles                                   # an obstacle is in view
    still = tmp_path / "still.png"
    done = subprocess.run([str(REPO / "scripts" / "render.sh"), str(run), "--out", str(still),
                           "--still", "2.0"], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and still.stat().st_size > 1000, done.stderr


def test_render_refuses_what_it_cannot_show(tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl")
    for args, message in [([str(tmp_path / "nosuch"), "--out", str(tmp_path / "v.mp4")],
                           "no such run folder or bag"),
                          ([str(tmp_path), "--out", str(tmp_path / "v.mp4")],
                           "not a readable rosbag2 bag"),
                          ([str(tmp_path), "--out", str(tmp_path / "no" / "v.mp4")],
                           "no such folder"),
                          ([str(tmp_path), "--out", "v.mp4", "--size", "641x360"], "even sizes")]:
        done = subprocess.run([str(REPO / "scripts" / "render.sh"), *args], env=env,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 2 and message in done.stderr, done.stderr
        assert "Traceback" not in done.stderr
