"""Small helpers every node shares: parameters with descriptors, a clean main().

``declare(node, "look_ahead", 3.0, "LOS look-ahead distance Delta, m (eq. 4.2)", 0.1, 50.0)``
declares a parameter with a description and a range, so it shows in
``ros2 param describe`` and is checked when set from a params file.

``run_node(MyNode)`` is the body of every console-script ``main``: it spins the
node until SIGINT or SIGTERM, then destroys it and shuts rclpy down cleanly
(``node.on_shutdown()`` runs first if the node defines it, e.g. to close a bag).

Executor: rclpy's ``EventsExecutor`` (``rclpy.experimental``, implemented in
C++): a callback costs a fraction of what the Python ``SingleThreadedExecutor``
spends rebuilding its wait set every time, which was half of every node's CPU
time in the lockstep graph (docs/benchmarks.md, "Speed of the lockstep graph").
Its ``spin()`` does not return when a signal shuts the context down, so the
nodes spin it one event at a time and re-check the context.
"""
from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from .stop_watchdog import arm_stop_watchdog


def declare(node: Node, name: str, default: Any, description: str,
            low: float | None = None, high: float | None = None,
            read_only: bool = False) -> Any:
    """Declare ``name`` with a descriptor; return its (possibly overridden) value.

    A range is attached when both ``low`` and ``high`` are given: a float range
    for float defaults, an integer range for int defaults. An integer override
    of a float parameter is accepted as that float.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    # A float parameter given as an integer ("gain: 3" in a params file or a
    # scenario) would be rejected by rclpy as the wrong type; take it as 3.0.
    # The override is read by a first, untyped declaration, then undeclared.
    ignore_override = False
    if isinstance(default, float):
        given = node.declare_parameter(name, default,
                                       ParameterDescriptor(dynamic_typing=True)).value
        node.undeclare_parameter(name)
        if isinstance(given, int) and not isinstance(given, bool):
            default, ignore_override = float(given), True
    if low is not None and high is not None:
        if isinstance(default, bool):
            raise TypeError(f"{name}: a boolean parameter has no range")
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                                  to_value=float(high))]
    return node.declare_parameter(name, default, descriptor, ignore_override=ignore_override).value


# How often the spin loop re-checks that rclpy is still up, s: a safety net only,
# the shutdown guard condition wakes the executor at once.
_SPIN_CHECK_PERIOD = 0.25
_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
# s from a stop signal to SIGKILL when a node does not stop (a callback stuck in C
# code): well above a normal stop (< 0.5 s with the bag closed), within the 2 s a
# user waits for Ctrl-C (docs/running.md, "Stopping").
NODE_STOP_GRACE = 1.5


def _note_stop_signal(signum: int, frame: object) -> None:
    """Python-level SIGINT/SIGTERM handler: nothing to do, rclpy has shut down already.

    rclpy's C handlers (installed by ``rclpy.init``) shut the context down and
    then chain to this one. Python's default SIGINT handler would raise
    KeyboardInterrupt at whatever bytecode the main thread is running; inside
    a pybind11 call (e.g. taking a message) it surfaces as ``RuntimeError:
    Unable to convert call argument`` and the node exits with status 1.
    """


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node, spin until SIGINT/SIGTERM, shut down cleanly; exit code 0.

    SIGINT and SIGTERM are blocked while rclpy starts and the node is built,
    so a signal that arrives then is delivered once the node spins and
    ``node.on_shutdown()`` always runs on a whole node. Threads started
    meanwhile (DDS, a node's own workers) inherit the block, so the signals
    always reach the main thread. ``on_shutdown`` runs after the context is
    down: close files there, do not publish. A node that has not stopped
    :data:`NODE_STOP_GRACE` s after the signal is killed by its stop watchdog.
    """
    return run_nodes([factory], args)


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None) -> int:
    """:func:`run_node` for several nodes in one process on one executor (ROS 2
    composition): built in the given order, shut down in reverse order."""
    for signum in _STOP_SIGNALS:
        signal.signal(signum, _note_stop_signal)
    arm_stop_watchdog(NODE_STOP_GRACE, Path(sys.argv[0]).name)
    unblocked = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    rclpy.init(args=list(args) if args is not None else sys.argv)
    nodes: list[Node] = []
    try:
        executor = EventsExecutor()
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        signal.pthread_sigmask(signal.SIG_SETMASK, unblocked)   # a held signal lands here
        while rclpy.ok():
            executor.spin_once(timeout_sec=_SPIN_CHECK_PERIOD)
    except ExternalShutdownException:
        pass
    except RuntimeError:     # rclpy's RCLError (no public name) is a RuntimeError
        if rclpy.ok():       # a real failure, not the context going down under us
            raise
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, unblocked)
        for node in reversed(nodes):
            shutdown = getattr(node, "on_shutdown", None)
            if shutdown is not None:
                shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def set_remote_parameter(node: Node, target: str, name: str, value: Any, timeout: float,
                         executor: Executor | None = None) -> str | None:
    """Set parameter ``name`` of node ``target``, as ``ros2 param set`` does.

    Calls ``/<target>/set_parameters`` and spins until the answer or ``timeout``
    seconds: ``executor`` if the node already is in one, else a new one.
    Returns None on success, else why not.
    """
    from rcl_interfaces.srv import SetParameters

    client = node.create_client(SetParameters, f"/{target}/set_parameters")
    try:
        if not client.wait_for_service(timeout_sec=timeout):
            return f"no /{target}/set_parameters service within {timeout:g} s"
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        future = client.call_async(request)
        if executor is not None:
            executor.spin_until_future_complete(future, timeout_sec=timeout)
        else:
            own = SingleThreadedExecutor(context=node.context)
            own.add_node(node)
            own.spin_until_future_complete(future, timeout_sec=timeout)
            own.remove_node(node)
            own.shutdown()
        if not future.done() or future.result() is None:
            return f"/{target}/set_parameters did not answer within {timeout:g} s"
        result = future.result().results[0]
        return None if result.successful else f"rejected: {result.reason}"
    finally:
        node.destroy_client(client)
