"""Node processes: start executables with their logs, and stop them all, bounded.

Each child runs in its own session (process group) with stdout and stderr in
``log_dir/<name>.log``, and gets SIGTERM from the kernel if its parent dies
(``PR_SET_PDEATHSIG``). Stopping sends SIGINT to the whole group and SIGKILL
after a timeout. The runner, the live graph and the tests use this one copy.

Executables are found next to ``sys.executable`` (the console scripts of
``.venv``), else through the ament index at ``<prefix>/lib/<package>/`` (a
``colcon build`` install, sourced).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .errors import RunError
from .graph import NodeSpec
from .params import ros_arguments

STOP_TIMEOUT = 10.0          # s wall a node gets to exit after SIGINT before SIGKILL
# s from a stop signal to SIGKILL of a supervisor (the runner, the live graph) stuck in C
# code, e.g. in the analysis (usm_msgs_py.stop_watchdog); one that is not stops its nodes
# in two parallel stages, in about 1.3 s on the 2-core reference machine.
SUPERVISOR_STOP_GRACE = 1.9
_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)     # loaded before any fork


def _die_with_parent() -> None:
    """preexec_fn: the kernel sends SIGTERM to the child when its parent dies."""
    _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)


def find_executable(executable: str, package: str | None = None) -> Path:
    """The path of console script ``executable`` of ``package``; RunError (code 2) if
    neither ``.venv`` nor the ament index has it."""
    beside = Path(sys.executable).parent / executable
    if beside.exists():
        return beside
    if package is not None:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
        try:
            installed = Path(get_package_prefix(package)) / "lib" / package / executable
        except PackageNotFoundError:
            installed = None
        if installed is not None and installed.exists():
            return installed
    raise RunError(f"{executable}: executable not found in {beside.parent} nor in the ament "
                   f"index{f' (package {package})' if package else ''}; run scripts/setup.sh", 2)


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log: Path

    def tail(self, lines: int = 15) -> str:
        try:
            text = self.log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join("    " + line for line in text[-lines:])


@dataclass
class Processes:
    env: dict[str, str]
    log_dir: Path
    children: list[Child] = field(default_factory=list)

    def start(self, executable: str, *args: str, name: str | None = None,
              package: str | None = None) -> Child:
        """Start ``executable args...`` as child ``name`` (default: the executable),
        its output in ``log_dir/<name>.log``."""
        name = name or executable
        argv = [str(find_executable(executable, package)), *args]
        log_path = self.log_dir / f"{name}.log"
        with open(log_path, "w") as log:
            log.write("$ " + " ".join(argv) + "\n")
            log.flush()
            proc = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, start_new_session=True,
                                    preexec_fn=_die_with_parent)
        child = Child(name, proc, log_path)
        self.children.append(child)
        return child

    def start_node(self, spec: NodeSpec, params_files: Sequence[Path],
                   ros_args: Sequence[str] = (), nodes: Sequence[str] = ()) -> Child:
        """Start graph node ``spec`` (with ``nodes`` as its arguments: the composed
        container) with sim time, ``params_files`` and further ``ros_args`` (remaps)."""
        return self.start(spec.executable, *nodes,
                          *ros_arguments(list(params_files), list(ros_args)),
                          name=spec.name, package=spec.package)

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system) each running child has used so far, s."""
        out = {}
        for child in self.children:
            try:
                fields = Path(f"/proc/{child.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[child.name] = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        return out

    def exited(self) -> Child | None:
        return next((c for c in self.children if c.proc.poll() is not None), None)

    def stop(self, child: Child, timeout: float = STOP_TIMEOUT) -> int:
        """Stop one child (:meth:`stop_together`); its exit code."""
        self.stop_together([child], timeout)
        return child.proc.returncode

    def stop_together(self, children: Sequence[Child], timeout: float = STOP_TIMEOUT) -> None:
        """SIGINT to every one of ``children`` at once, then wait; SIGKILL after ``timeout`` s
        (a node's own stop watchdog normally ends it within ``NODE_STOP_GRACE``)."""
        for child in children:
            if child.proc.poll() is None:
                _signal_group(child.proc.pid, signal.SIGINT)
        deadline = time.monotonic() + timeout
        for child in children:
            try:
                child.proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                print(f"{child.name} did not stop within {timeout:.0f} s of SIGINT; killing it",
                      file=sys.stderr)
                _signal_group(child.proc.pid, signal.SIGKILL)
                child.proc.wait()
            # whatever the node left in its group (it should be nothing)
            _signal_group(child.proc.pid, signal.SIGKILL)

    def stop_all(self, last: Collection[str] = ()) -> None:
        """Every child together, then those named in ``last`` (e.g. the recorder, so
        that it records whatever the others sent last)."""
        self.stop_together([c for c in self.children if c.name not in last])
        self.stop_together([c for c in self.children if c.name in last])


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass
