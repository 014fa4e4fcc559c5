"""A stop watchdog: SIGINT or SIGTERM ends the process within a grace period,
even when its main thread is stuck in C code that holds the GIL.

Python runs a signal's handler only between two bytecodes of the main thread,
so a computation stuck inside a C extension (an FCL query that never returns)
ignores Ctrl-C, and no Python thread can help while it holds the GIL. The C
part of Python's signal handling still runs at once: it writes the signal's
number to the *wakeup fd* (:func:`signal.set_wakeup_fd`). The watchdog is a
small separate process reading that pipe. After the first signal byte it waits
``grace`` seconds; if the process has not exited by then (its end of the pipe
closes when it does), the watchdog says so on stderr and sends SIGKILL.

A process that stops in time is never touched, so on a normal stop every node
still closes its files. A process whose own handler has run, and so is not
stuck, may :func:`disarm_stop_watchdog` to take the time its bounded clean-up
needs. Only a handler installed with :func:`signal.signal`
writes the wakeup fd: arm the watchdog after installing the SIGINT/SIGTERM
handlers (rclpy's C handlers chain to them). The watchdog runs in its own
session, so a terminal's Ctrl-C reaches only the process it guards.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys

# The watchdog process. argv: guarded pid, grace in s, the guarded process's name.
_WATCHDOG = r"""
import os, select, signal, sys, time
pid, grace, name = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
if not os.read(0, 1):
    sys.exit(0)                      # the guarded process exited without a signal
deadline = time.monotonic() + grace
while True:
    left = deadline - time.monotonic()
    if left <= 0 or not select.select([0], [], [], left)[0]:
        sys.stderr.write(f"{name}: did not stop within {grace:g} s of the stop signal; "
                         f"killed by its stop watchdog\n")
        os.kill(pid, signal.SIGKILL)
        sys.exit(0)
    if not os.read(0, 4096):
        sys.exit(0)                  # it exited in time
"""

_armed: tuple[subprocess.Popen, int] | None = None      # the watchdog, the pipe's write end


def arm_stop_watchdog(grace: float, name: str) -> None:
    """Guard this process: killed ``grace`` s after a stop signal it has not
    obeyed. Call from the main thread once the stop handlers are installed;
    a second call does nothing."""
    global _armed
    if not grace > 0.0:
        raise ValueError(f"grace: must be > 0 s, got {grace!r}")
    if _armed is not None:
        return
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    os.set_inheritable(write_end, False)
    watchdog = subprocess.Popen(
        [sys.executable, "-I", "-S", "-c", _WATCHDOG, str(os.getpid()), repr(grace), name],
        stdin=read_end, stdout=subprocess.DEVNULL, start_new_session=True)
    os.close(read_end)
    signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    _armed = (watchdog, write_end)


def disarm_stop_watchdog() -> None:
    """Stop guarding this process: the watchdog exits (its pipe closes) without a kill,
    even one already counting down. Call from the main thread."""
    global _armed
    if _armed is None:
        return
    watchdog, write_end = _armed
    signal.set_wakeup_fd(-1)
    os.close(write_end)
    watchdog.wait()
    _armed = None
