"""Base of the controller nodes in the simulator's lockstep (docs/architecture.md).

A :class:`LockstepNode` builds its :class:`~usm_motion_control.kinematics.UsmKinematics`
from ``/robot_description`` (URDF, transient-local) and feeds its stamped
inputs to a :class:`~usm_msgs_py.lockstep.StampMatcher`. For every stamp the
matcher releases, :meth:`LockstepNode.on_tick` computes once and answers with
:meth:`LockstepNode.send`; a trigger input carrying the stamp last answered gets
the same answer again (:class:`~usm_msgs_py.lockstep.AnswerCache`).

Every answer may carry a ``/usm/status``; :class:`~usm_msgs_py.status_rate.StatusRate`
lets through one per ``status_period`` of simulated time and any that changes
(parameter ``status_period``; the subclass names its event keys).

A subclass declares its parameters, creates its publishers, then calls
:meth:`LockstepNode.subscribe_inputs`; it overrides :meth:`on_model` (called
once the model is built) and :meth:`on_tick`, and :meth:`ready` when it needs
more than the model before taking inputs in.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import partial
from typing import Any, NamedTuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from usm_msgs_py import contract
from usm_msgs_py.convert import status_array, time_from_msg
from usm_msgs_py.lockstep import AnswerCache, StampMatcher
from usm_msgs_py.node_tools import declare
from usm_msgs_py.status_rate import StatusRate

from .kinematics import UsmKinematics


class InputError(ValueError):
    """A message that cannot be used (logged, ignored)."""


class Input(NamedTuple):
    """A stamped input: matcher name, message type, topic, QoS."""
    name: str
    msg_type: type
    topic: str
    qos: QoSProfile


class LockstepNode(Node):
    """A node answering each stamp of its matched inputs once (module docstring).

    ``replace_model``: a later ``/robot_description`` replaces the model
    (otherwise the first good one is kept, unparsed repeats ignored).
    ``warn_without_model``: inputs arriving before the model are reported with
    a throttled warning (otherwise silently left for the simulator's re-send).
    ``status_events``: status keys published on the tick they change.
    """

    def __init__(self, node_name: str, replace_model: bool = False,
                 warn_without_model: bool = False, status_events: Sequence[str] = ()) -> None:
        super().__init__(node_name)
        period = declare(self, "status_period", 0.5,
                         "s of simulated time between two /usm/status of this node (0 = every "
                         "tick); a status that changes level, message or an event key is "
                         f"always sent (event keys: {', '.join(status_events) or 'none'})",
                         0.0, 3600.0)
        self.status_rate = StatusRate(int(round(period * 1e9)), status_events)
        self.node_name = node_name
        self.replace_model = replace_model
        self.warn_without_model = warn_without_model
        self.kin: UsmKinematics | None = None
        self.matcher: StampMatcher | None = None
        self.answer = AnswerCache()
        self.pub_status = self.create_publisher(DiagnosticArray, contract.STATUS,
                                                contract.STATUS_QOS)
        self.create_subscription(String, contract.ROBOT_DESCRIPTION, self._on_description,
                                 contract.LATCHED_QOS)

    def subscribe_inputs(self, inputs: Sequence[Input], trigger: str, exact: bool = True) -> None:
        """Subscribe ``inputs`` (in this order) and match them by stamp (StampMatcher)."""
        self.matcher = StampMatcher([i.name for i in inputs], trigger=trigger, exact=exact)
        for i in inputs:
            self.create_subscription(i.msg_type, i.topic, partial(self._on_input, i.name), i.qos)

    # -- hooks ------------------------------------------------------------------------
    def on_model(self, kin: UsmKinematics, urdf: str) -> None:
        """The model was built from ``urdf``; set up what depends on it. An exception
        here rejects the description like a bad URDF (error log, model unchanged)."""

    def ready(self) -> bool:
        """Whether inputs are taken in now (default: once the model is known). What
        arrives before is not consumed: in lockstep the simulator re-publishes the
        t_0 state until it is answered."""
        if self.kin is None and self.warn_without_model:
            self.get_logger().warning("no /robot_description yet: input not used",
                                      throttle_duration_sec=1.0)
        return self.kin is not None

    def on_tick(self, stamp: int, msgs: dict[str, Any]) -> None:
        """Compute the answer to the inputs ``msgs`` (by input name) stamped ``stamp``."""
        raise NotImplementedError

    # -- helpers ----------------------------------------------------------------------
    def send(self, stamp: int, *outputs: tuple[Publisher, Any] | None) -> None:
        """Publish ``(publisher, message)`` pairs (None: nothing) as the answer to
        ``stamp``; they are re-sent when the trigger input repeats that stamp."""
        self.answer.send(stamp, outputs)

    def status(self, stamp: int, values: Mapping[str, str], message: str,
               level: bytes = DiagnosticStatus.OK) -> tuple[Publisher, DiagnosticArray] | None:
        """The ``/usm/status`` output of the answer to ``stamp`` for :meth:`send`, or
        None when :attr:`status_rate` holds it back; a repeated stamp re-sends what
        its answer had."""
        if not self.status_rate.due(stamp, level, message, values):
            return None
        return self.pub_status, status_array(self.node_name, stamp, values, message, level)

    # -- callbacks --------------------------------------------------------------------
    def _on_description(self, msg: String) -> None:
        if self.kin is not None and not self.replace_model:
            return
        try:
            kin = UsmKinematics(msg.data)
            self.on_model(kin, msg.data)
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError on bad URDF
            self.get_logger().error(f"cannot build the model from /robot_description: {exc}")
            return
        self.kin = kin

    def _on_input(self, name: str, msg: Any) -> None:
        if not self.ready():
            return
        stamp = time_from_msg(msg.header.stamp)
        if name == self.matcher.trigger and self.answer.resend(stamp):
            return
        released = self.matcher.add(name, stamp, msg)
        if released is not None:
            self.on_tick(*released)
