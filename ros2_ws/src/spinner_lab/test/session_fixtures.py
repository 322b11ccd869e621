"""Test helpers: CDR messages built with rosbags (independent of the code under test)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore
from spinner_lab.session import QosProfile, SessionWriter, TopicInfo, type_hash

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types
STRING = "std_msgs/msg/String"
IMAGE = "sensor_msgs/msg/Image"
ARRAY = "std_msgs/msg/Float64MultiArray"
DIAG = "diagnostic_msgs/msg/DiagnosticArray"


def cdr(msg: object, type_name: str) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(msg, type_name))


def string_cdr(text: str) -> bytes:
    return cdr(_T[STRING](data=text), STRING)


def image_cdr(i: int, width: int = 8, height: int = 4) -> bytes:
    header = _T["std_msgs/msg/Header"](stamp=_T["builtin_interfaces/msg/Time"](sec=i, nanosec=7), frame_id="cam")
    data = (np.arange(width * height, dtype=np.uint16) * (i + 1) % 256).astype(np.uint8)
    msg = _T[IMAGE](header=header, height=height, width=width, encoding="mono8", is_bigendian=0,
                    step=width, data=data)
    return cdr(msg, IMAGE)


def array_cdr(values: np.ndarray) -> bytes:
    layout = _T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return cdr(_T[ARRAY](layout=layout, data=np.asarray(values, dtype=np.float64)), ARRAY)


def topic(name: str, type_name: str, **qos) -> TopicInfo:
    return TopicInfo(name=name, type=type_name, offered_qos_profiles=(QosProfile(**qos),),
                     type_description_hash=type_hash(type_name))


def write_session(bag_dir: Path, n: int = 30, period_ns: int = 10_000_000, latched: bool = True,
                  **writer_kwargs) -> list[tuple]:
    """A session with a string, an image and an array topic (latched unless told); returns what was written."""
    written = []
    t0 = 1_700_000_000_000_000_000
    with SessionWriter(bag_dir, **writer_kwargs) as w:
        w.add_topic(topic("/chatter", STRING))
        w.add_topic(topic("/camera/image_raw", IMAGE, reliability="best_effort"))
        w.add_topic(topic("/accel", ARRAY, durability="transient_local" if latched else "volatile", depth=1))
        for i in range(n):
            t = t0 + i * period_ns
            for name, data in (("/chatter", string_cdr(f"m{i}")), ("/camera/image_raw", image_cdr(i)),
                               ("/accel", array_cdr(np.linspace(0, 1, 16) * i))):
                w.write(name, data, t, t - 1000)
                written.append((name, data, t, t - 1000))
    return written
