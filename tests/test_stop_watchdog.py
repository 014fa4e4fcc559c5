"""usm_msgs_py.stop_watchdog: a stop signal ends a process stuck in C code within 2 s.

The stuck computation is ``sum(itertools.repeat(1, 10**13))``: a C loop that
holds the GIL and never reaches a bytecode boundary, so Python's own signal
handling cannot run (as in the FCL query that once never returned).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

STOP_BOUND = 2.0      # s, issue 16: every long-running process stops within 2 s
STUCK = "import itertools; print('stuck', flush=True); sum(itertools.repeat(1, 10**13))"


def _stop_time(script: str, env: dict[str, str] | None = None, sig: int = signal.SIGINT,
               ready: str = "stuck") -> tuple[float, subprocess.CompletedProcess]:
    """Start ``script``, wait for its ``ready`` line, send ``sig``; wall time to exit
    and the finished process (``args`` holds its pid)."""
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stdout:
            if line.strip() == ready:
                break
        time.sleep(0.3)                      # well inside the stuck call
        start = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
        return time.monotonic() - start, subprocess.CompletedProcess(proc.pid, proc.returncode,
                                                                     out, err)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _watchdogs_of(pid: int) -> list[str]:
    """Pids of the live watchdog processes guarding ``pid`` (argv: python -I -S -c CODE PID ...)."""
    found = []
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if len(argv) > 5 and argv[1:4] == [b"-I", b"-S", b"-c"] and argv[5] == str(pid).encode():
            found.append(proc.name)
    return found


@pytest.mark.integration
def test_watchdog_runs_beside_its_process():
    script = "import time; from usm_msgs_py.stop_watchdog import arm_stop_watchdog; " \
             "arm_stop_watchdog(0.5, 'probe'); print('up', flush=True); time.sleep(30)"
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "up"
        assert len(_watchdogs_of(proc.pid)) == 1
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 5.0
    while _watchdogs_of(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _watchdogs_of(proc.pid) == []     # even a SIGKILLed process takes its watchdog along


@pytest.mark.integration
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_stuck_computation_stops_within_bound(sig):
    script = textwrap.dedent(f"""
        import signal, sys
        from usm_msgs_py.stop_watchdog import arm_stop_watchdog
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
        arm_stop_watchdog(1.5, "probe")
        {STUCK}
    """)
    elapsed, done = _stop_time(script, sig=sig)
    assert done.returncode == -signal.SIGKILL
    assert "probe: did not stop within 1.5 s of the stop signal" in done.stderr
    assert elapsed < STOP_BOUND


@pytest.mark.integration
def test_a_process_that_stops_in_time_is_left_alone():
    script = textwrap.dedent("""
        import time
        from usm_msgs_py.stop_watchdog import arm_stop_watchdog
        arm_stop_watchdog(0.5, "probe")
        print("stuck", flush=True)
        try:
            time.sleep(60)
        except KeyboardInterrupt:
            time.sleep(0.2)               # a clean stop that takes a moment
            print("cleaned up", flush=True)
    """)
    elapsed, done = _stop_time(script)
    assert done.returncode == 0, done.stderr
    assert "cleaned up" in done.stdout and "watchdog" not in done.stderr
    time.sleep(0.2)
    assert _watchdogs_of(done.args) == []       # the watchdog went with its process


def test_grace_must_be_positive():
    from usm_msgs_py.stop_watchdog import arm_stop_watchdog
    with pytest.raises(ValueError, match="grace: must be > 0 s"):
        arm_stop_watchdog(0.0, "probe")


@pytest.mark.integration
def test_node_with_a_stuck_callback_stops_within_bound(ros_env):
    script = textwrap.dedent(f"""
        from rclpy.node import Node
        from usm_msgs_py.node_tools import run_node

        class Stuck(Node):
            def __init__(self):
                super().__init__("stuck_probe")
                self.create_timer(0.05, self.tick)

            def tick(self):
                {STUCK}

        raise SystemExit(run_node(Stuck))
    """)
    elapsed, done = _stop_time(script, env=ros_env)
    assert done.returncode == -signal.SIGKILL
    assert "did not stop within 1.5 s" in done.stderr
    assert elapsed < STOP_BOUND


@pytest.mark.integration
def test_analysis_cli_stuck_in_c_stops_within_bound(tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    script = textwrap.dedent(f"""
        import usm_guidance.analysis.cli as cli
        def stuck(*args, **kwargs):
            {STUCK}
        cli.analyze = stuck
        raise SystemExit(cli.analyze_main([{str(bag)!r}, "--out", {str(tmp_path / 'out')!r}]))
    """)
    elapsed, done = _stop_time(script, env=dict(os.environ))
    assert done.returncode == -signal.SIGKILL
    assert "analyze.sh: did not stop" in done.stderr
    assert elapsed < STOP_BOUND


@pytest.mark.integration
def test_disarmed_watchdog_lets_a_slow_clean_up_finish():
    script = textwrap.dedent("""
        import signal, time
        from usm_msgs_py.stop_watchdog import arm_stop_watchdog, disarm_stop_watchdog

        def stop(*_):
            disarm_stop_watchdog()          # the handler ran: not stuck
            time.sleep(1.0)                 # a bounded clean-up longer than the grace
            print("cleaned up", flush=True)
            raise SystemExit(130)

        signal.signal(signal.SIGINT, stop)
        arm_stop_watchdog(0.3, "probe")
        print("stuck", flush=True)
        time.sleep(60)
    """)
    elapsed, done = _stop_time(script)
    assert done.returncode == 130, done.stderr
    assert "cleaned up" in done.stdout and "watchdog" not in done.stderr


@pytest.mark.integration
def test_runner_stuck_in_c_stops_within_bound(ros_env, tmp_path):
    script = textwrap.dedent(f"""
        import usm_bringup.run_scenario as runner

        class StuckWatcher:
            def __init__(self, scenario):
                {STUCK}

        runner.Watcher = StuckWatcher
        raise SystemExit(runner.main(["straight_line", "--out", {str(tmp_path / 'run')!r}]))
    """)
    elapsed, done = _stop_time(script, env=ros_env)
    assert done.returncode == -signal.SIGKILL
    assert "run_scenario: did not stop within 1.9 s" in done.stderr
    assert elapsed < STOP_BOUND
