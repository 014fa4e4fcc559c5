"""usm_bringup.processes: executables are found in .venv or through the ament index, and a
child's exit, log and exit code are seen."""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

from usm_bringup.errors import RunError
from usm_bringup.processes import Processes, find_executable


def test_console_scripts_of_the_venv_come_first():
    assert find_executable("usm_run_scenario") == Path(sys.executable).parent / "usm_run_scenario"


def test_an_installed_package_is_found_through_the_ament_index(tmp_path, monkeypatch):
    """A colcon install: <prefix>/share/ament_index/resource_index/packages/<package> marks
    the package, its executables are in <prefix>/lib/<package>/."""
    prefix = tmp_path / "install"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "usm_example").touch()
    exe = prefix / "lib" / "usm_example" / "example_node"
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/bin/sh\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'other'}{os.pathsep}{prefix}")
    assert find_executable("example_node", "usm_example") == exe
    with pytest.raises(RunError, match="missing_node: executable not found") as exc:
        find_executable("missing_node", "usm_example")
    assert exc.value.code == 2
    with pytest.raises(RunError, match=r"package usm_not_installed"):
        find_executable("example_node", "usm_not_installed")


@pytest.mark.integration
def test_an_exited_child_is_seen_with_its_code_and_log(tmp_path):
    procs = Processes(dict(os.environ), tmp_path)
    child = procs.start("usm_composed", name="composed")        # no node: refused, code 2
    deadline = time.monotonic() + 60
    while procs.exited() is None:
        assert time.monotonic() < deadline, "usm_composed did not exit"
        time.sleep(0.05)
    assert procs.exited() is child and child.proc.returncode == 2
    assert child.log == tmp_path / "composed.log"
    log = child.log.read_text()
    assert log.startswith(f"$ {Path(sys.executable).parent / 'usm_composed'}")
    assert "usage: usm_composed NODE" in child.tail()
    assert procs.stop(child) == 2                                # stopping an exited child is fine
