"""``suspension graph --foxglove``: a Foxglove WebSocket client receives the live states."""

import json
import socket
import struct
import threading
import time

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from suspension_msgs_py import topics
from suspension_msgs_py.ros import convert

# (After the project's modules: the import-order check ranks them all as third-party.)
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

CHANNEL_STATE = topics.absolute(topics.STATE)

pytestmark = pytest.mark.e2e

#: The Foxglove WebSocket protocol and its successor, which foxglove-sdk 0.30 speaks.
SUBPROTOCOLS = ('foxglove.websocket.v1', 'foxglove.sdk.v1')
MESSAGE_DATA = 0x01     # server binary opcode: subscription id, log time, payload


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


class Client(threading.Thread):
    """Connects, subscribes to /suspension/state, keeps every message's payload."""

    def __init__(self, port: int, deadline: float):
        super().__init__(daemon=True)
        self.port, self.deadline = port, deadline
        self.channels: dict[str, dict] = {}
        self.payloads: list[bytes] = []
        self.error: BaseException | None = None
        self.stop = threading.Event()
        self.subprotocol = None

    def run(self):
        try:
            self._run()
        except ConnectionClosed:
            pass        # the graph ended and stopped the server
        except BaseException as exc:    # reported by the test
            self.error = exc

    def _run(self):
        while True:     # the server starts with the graph
            try:
                with connect(f'ws://127.0.0.1:{self.port}', subprotocols=list(SUBPROTOCOLS),
                             open_timeout=5) as ws:
                    self.subprotocol = ws.subprotocol
                    return self._receive(ws)
            except OSError:
                if time.monotonic() > self.deadline:
                    raise
                time.sleep(0.1)

    def _receive(self, ws):
        subscribed = False
        while not self.stop.is_set() and time.monotonic() < self.deadline:
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                message = json.loads(frame)
                if message['op'] == 'advertise':
                    self.channels.update({c['topic']: c for c in message['channels']})
                if not subscribed and CHANNEL_STATE in self.channels:
                    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                        {'id': 7, 'channelId': self.channels[CHANNEL_STATE]['id']}]}))
                    subscribed = True
            elif frame[0] == MESSAGE_DATA:
                subscription, _log_time = struct.unpack_from('<IQ', frame, 1)
                assert subscription == 7
                self.payloads.append(bytes(frame[13:]))


def test_foxglove_client_receives_the_states_the_graph_recorded():
    from suspension_sim.app.graph import run_graph

    port = free_port()
    client = Client(port, time.monotonic() + 300)
    client.start()
    try:
        result = run_graph('bump', 'passive', duration=1.0, timeout=300, progress=False,
                           foxglove_port=port)
    finally:
        client.stop.set()
        client.join(timeout=30)
    assert client.error is None, repr(client.error)
    assert result.ok, (result.exit_codes, result.notes)
    assert client.subprotocol in SUBPROTOCOLS
    state = client.channels[CHANNEL_STATE]
    assert state['encoding'] == 'cdr' and state['schemaName'] == 'sensor_msgs/msg/JointState'
    assert state['schemaEncoding'] == 'ros2msg' and 'MSG: std_msgs/Header' in state['schema']
    # Each channel is named as in a bag: the topic's root name.
    assert set(client.channels) == {topics.absolute(name) for name in topics.TOPIC_TYPES}
    # How many depends on when the client subscribed (no timing promise): each one counts.
    assert client.payloads
    record = result.record
    index = {round(t * 1e9): i for i, t in enumerate(record.t)}
    seen = []
    for payload in client.payloads:
        msg = deserialize_message(payload, JointState)
        seen.append(i := index[convert.stamp_ns(msg.header.stamp)])
        assert list(msg.name) == list(topics.STATE_CHANNELS)
        np.testing.assert_array_equal(
            msg.position, [record[name][i] for name in topics.STATE_CHANNELS])
    # In the plant's order. Sample 0 is re-offered every 0.25 s until the controller's
    # first answer (1006 payloads for 1001 samples on a loaded machine): it alone may repeat.
    assert seen == sorted(seen)
    assert len(set(seen)) == len(seen) - max(seen.count(0) - 1, 0), seen[:10]
