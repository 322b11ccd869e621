"""`spinner-lab view SESSION`: a recorded session served with playback control, read by a protocol client.

The session is written with the project's SessionWriter (spinners/state at 10 Hz with known
angles, and a lossless PNG camera topic); `spinner-lab view` runs as its own process; the client
(tests/foxglove_client.py, subprotocol foxglove.sdk.v1) seeks, plays, pauses and changes the rate.
"""

from __future__ import annotations

import asyncio
import socket
import subprocess

import cv2
import numpy as np
import pytest
from foxglove_client import FoxgloveClient
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from spinner_lab.session import SessionWriter, TopicInfo, message_definition
from spinner_lab.session.qos import QosProfile

pytestmark = [pytest.mark.integration]

STATE = "spinner_interfaces/msg/SpinnerStateArray"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
T0_NS = 1_700_000_000_000_000_000
PERIOD_NS = 100_000_000  # 10 Hz
N = 200  # 20 s


def _store():
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(message_definition(STATE), STATE))
    return store


def _theta(i: int) -> float:
    return 0.01 * i


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    bag = tmp_path_factory.mktemp("view") / "bag"
    store = _store()
    types = store.types
    qos = (QosProfile(history="keep_last", depth=10, reliability="reliable", durability="volatile"),)
    png = cv2.imencode(".png", np.full((24, 48), 128, dtype=np.uint8))[1].tobytes()
    with SessionWriter(bag) as w:
        w.add_topic(TopicInfo(name="/spinners/state", type=STATE, offered_qos_profiles=qos))
        w.add_topic(TopicInfo(name="/camera/image_raw/compressed", type=COMPRESSED, offered_qos_profiles=qos))
        for i in range(N):
            t = T0_NS + i * PERIOD_NS
            stamp = types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
            header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="camera")
            spinners = [types["spinner_interfaces/msg/SpinnerState"](
                id=k, position_mm=types["geometry_msgs/msg/Point"](x=-1.0 + 2 * k, y=0.0, z=0.0),
                theta_rad=_theta(i) * k, omega_rad_s=0.1, quality=1.0, status=0, unwrap_reset=False, design="main",
                chirality=1) for k in (1, 2)]
            msg = types[STATE](header=header, frame_index=i, source="replay", spinners=spinners)
            w.write("/spinners/state", bytes(store.serialize_cdr(msg, STATE)), t, t)
            image = types[COMPRESSED](header=header, format="png", data=np.frombuffer(png, dtype=np.uint8))
            w.write("/camera/image_raw/compressed", bytes(store.serialize_cdr(image, COMPRESSED)), t, t)
    return bag


@pytest.fixture(scope="module")
def view(session):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(["spinner-lab", "view", str(session), "--port", str(port)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    yield f"ws://127.0.0.1:{port}", line
    proc.terminate()
    _out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err[-2000:]


async def _session_of(url: str, scenario):
    async with FoxgloveClient(url) as c:
        assert await c.pump(lambda r: c.channel("/spinners/state") and c.channel("/camera/view/compressed"), 20)
        return await scenario(c)


def test_view_prints_the_url_and_offers_the_sessions_topics(view):
    url, line = view
    assert url in line

    async def scenario(c):
        return c.received.server_info, {ch["topic"]: ch for ch in c.received.channels.values()}

    info, channels = asyncio.run(_session_of(url, scenario))
    assert "playbackControl" in info["capabilities"] and "time" in info["capabilities"]
    assert channels["/spinners/state"]["schemaName"] == STATE and channels["/spinners/state"]["encoding"] == "cdr"
    assert "/camera/image_raw/compressed" not in channels  # offered as JPEG on /camera/view/compressed


def test_seek_delivers_the_messages_of_that_time_and_pause_stops_them(view):
    url, _ = view
    seek_ns = T0_NS + 120 * PERIOD_NS  # 12 s into the session

    async def scenario(c):
        sub = await c.subscribe(c.channel("/spinners/state")["id"])
        cam = await c.subscribe(c.channel("/camera/view/compressed")["id"])
        await c.playback(play=True, speed=2.0, seek_ns=seek_ns, request_id="seek")
        await c.pump(lambda r: len(c.messages_of(sub)) >= 5 and c.messages_of(cam), 10)
        await c.playback(play=False, speed=2.0, request_id="pause")
        await c.pump(lambda r: any(s["request_id"] == "pause" for s in r.playback_states), 5)
        n_paused = len(c.messages_of(sub))
        await c.pump(timeout_s=0.6)
        return c, sub, cam, n_paused

    c, sub, cam, n_paused = asyncio.run(_session_of(url, scenario))
    states = {s["request_id"]: s for s in c.received.playback_states}
    assert states["seek"]["did_seek"] and states["seek"]["current_time"] == seek_ns
    assert states["seek"]["status"] == 0 and states["seek"]["speed"] == 2.0  # playing at the requested rate
    assert states["pause"]["status"] == 1
    store = _store()
    msgs = c.messages_of(sub)
    first_t, first = msgs[0]
    assert first_t == seek_ns  # the first message is the one recorded at the seek time
    decoded = store.deserialize_cdr(first, STATE)
    assert decoded.frame_index == 120 and decoded.spinners[1].theta_rad == pytest.approx(2 * _theta(120), abs=0)
    times = [t for t, _ in msgs]
    assert times == sorted(times) and all(t >= seek_ns for t in times)
    assert len(c.messages_of(sub)) <= n_paused + 1  # paused: nothing more arrives
    assert c.received.times_ns and seek_ns <= c.received.times_ns[-1] <= times[-1]
    image = store.deserialize_cdr(c.messages_of(cam)[0][1], COMPRESSED)
    assert image.format == "jpeg"
    assert cv2.imdecode(np.asarray(image.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED).shape == (24, 48)


def test_playing_to_the_end_announces_it(view):
    url, _ = view

    async def scenario(c):
        await c.playback(play=True, speed=50.0, seek_ns=T0_NS + (N - 10) * PERIOD_NS, request_id="near-end")
        await c.pump(lambda r: any(s["status"] == 3 for s in r.playback_states), 10)
        return c.received.playback_states

    states = asyncio.run(_session_of(url, scenario))
    assert states[-1]["status"] == 3 and states[-1]["current_time"] == T0_NS + (N - 1) * PERIOD_NS
