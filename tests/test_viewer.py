"""MuJoCo's passive viewer (scripts/sim.sh --viewer) on a real X display: Xvfb.

Skipped, with the reason, where Xvfb or ImageMagick's ``import`` is absent
(``apt-get install xvfb imagemagick``; scripts/setup.sh installs them where it may).
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
from PIL import Image

from conftest import REPO

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(shutil.which("Xvfb") is None or shutil.which("import") is None,
                                 reason="needs Xvfb and ImageMagick's import "
                                        "(apt-get install xvfb imagemagick)")]


def test_viewer_shows_the_robot_on_xvfb(ros_env, tmp_path):
    display = f":{200 + int(ros_env['ROS_DOMAIN_ID'])}"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    env = dict(ros_env, DISPLAY=display, MUJOCO_GL="glfw")
    sim = None
    try:
        time.sleep(1.0)
        sim = subprocess.Popen([str(REPO / "scripts" / "sim.sh"), "straight_line", "--realtime",
                                "--viewer"], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True)
        watched = subprocess.run([str(REPO / "scripts" / "status.sh"), "usm_sim", "--count", "4",
                                  "--timeout", "60"], env=ros_env, capture_output=True, text=True,
                                 timeout=120)
        assert watched.returncode == 0, watched.stderr
        rtf = float(re.search(r"real_time_factor=([0-9.]+)", watched.stdout.splitlines()[-1])[1])
        shot = tmp_path / "viewer.png"
        subprocess.run(["import", "-display", display, "-window", "root", str(shot)], check=True,
                       timeout=60)
        pixels = np.asarray(Image.open(shot).convert("RGB")).astype(int)
        r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
        orange = (r > 150) & (g > 60) & (g < 200) & (b < 90)          # the robot's colour
        print(f"viewer open: real-time factor {rtf:.2f}; {orange.sum()} robot pixels; {shot}")
        assert orange.sum() > 500
        assert 0.5 < rtf < 1.5          # realtime mode keeps the wall clock with the viewer open
    finally:
        if sim is not None and sim.poll() is None:
            os.killpg(sim.pid, signal.SIGINT)
            sim.wait(timeout=30)
        xvfb.terminate()
        xvfb.wait(timeout=30)
