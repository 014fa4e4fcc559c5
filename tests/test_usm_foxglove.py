"""usm_guidance.usm_foxglove: a WebSocket client sees the live scene of a realtime graph."""
from __future__ import annotations

import json
import time

import numpy as np
import pytest
from test_live_graph import Graph
from websockets.sync.client import connect

from conftest import InProcessProbe

pytestmark = pytest.mark.integration

URL = "ws://127.0.0.1:8765"
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def _connect(deadline: float):
    while True:
        try:
            return connect(URL, subprotocols=SUBPROTOCOLS, open_timeout=2)
        except OSError:
            assert time.monotonic() < deadline, f"no Foxglove server at {URL}"
            time.sleep(0.5)


def test_client_receives_channels_and_scene_updates(ros_env, tmp_path):
    graph = Graph(ros_env, "path_following", "--foxglove", "--logs", str(tmp_path / "logs"))
    probe = InProcessProbe("foxglove_probe")
    try:
        from nav_msgs.msg import Path as PathMsg

        from usm_msgs_py import contract, convert
        pub = probe.node.create_publisher(PathMsg, contract.PATH, contract.LATCHED_QOS)
        pub.publish(convert.path_to_msg(0, np.array([[0, 0, -5], [10, 0, -5.0]])))
        deadline = time.monotonic() + 90
        with _connect(deadline) as ws:
            channels = {}
            while not {"/scene", "/tf"} <= set(channels):
                message = json.loads(ws.recv(timeout=30))
                if message["op"] == "advertise":
                    channels |= {c["topic"]: c for c in message["channels"]}
            assert channels["/scene"]["schemaName"] == "foxglove.SceneUpdate"
            assert channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 1, "channelId": channels["/scene"]["id"]},
                {"id": 2, "channelId": channels["/tf"]["id"]}]}))
            got: dict[int, int] = {}
            while len(got) < 2 or min(got.values()) < 3:
                probe.settle(0.0)
                frame = ws.recv(timeout=60)
                if isinstance(frame, bytes) and frame[0] == 0x01:       # message data
                    subscription = int.from_bytes(frame[1:5], "little")
                    got[subscription] = got.get(subscription, 0) + 1
        assert got[1] >= 3 and got[2] >= 3                   # scene updates and transforms
    finally:
        probe.close()
        graph.stop()
    assert graph.proc.returncode == 0, graph.lines
    log = (tmp_path / "logs" / "usm_foxglove.log").read_text()
    assert "connect to ws://127.0.0.1:8765" in log


def test_runner_refuses_foxglove_without_realtime(tmp_path, capsys):
    from usm_bringup import run_scenario
    assert run_scenario.main(["straight_line", "--out", str(tmp_path / "o"), "--foxglove"]) == 2
    assert "--foxglove needs --realtime" in capsys.readouterr().err
