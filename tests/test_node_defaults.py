"""usm_bringup.node_defaults: config/*.yaml hold exactly what each node declares."""
from __future__ import annotations

import subprocess
import sys

import yaml

from usm_bringup.graph import NODES
from usm_bringup.params import config_dir


def test_config_files_are_the_declared_defaults(ros_env, tmp_path):
    """Built from the nodes themselves; a default changed in code without its config
    file (or the reverse) fails here. Regenerate: usm_node_defaults --write config/."""
    done = subprocess.run([sys.executable, "-m", "usm_bringup.node_defaults", "--write",
                           str(tmp_path)], env=ros_env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    for name in NODES:
        declared = yaml.safe_load((tmp_path / f"{name}.yaml").read_text())
        shipped = yaml.safe_load((config_dir() / f"{name}.yaml").read_text())
        assert declared == shipped, name
        assert set(declared[name]["ros__parameters"]) >= {"status_period"}, name


def test_one_node_prints_its_params_file_and_bad_names_are_refused(ros_env):
    done = subprocess.run([sys.executable, "-m", "usm_bringup.node_defaults", "wlos_guidance"],
                          env=ros_env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    params = yaml.safe_load(done.stdout)["wlos_guidance"]["ros__parameters"]
    assert params["look_ahead"] == 3.0 and "use_sim_time" not in params
    bad = subprocess.run([sys.executable, "-m", "usm_bringup.node_defaults", "no_such_node"],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "no_such_node" in bad.stderr
