"""What the Foxglove view offers, from live or recorded messages alike (ROS-free).

:class:`ViewChannels` turns (topic, type, CDR bytes, log time) into the view's
channels on a foxglove-sdk context:

- every topic as itself: ``ros2msg`` schema (the text the recording writes) + ``cdr``;
- the camera (``sensor_msgs/Image`` mono8, or the recording's lossless
  ``CompressedImage``) as ``sensor_msgs/msg/CompressedImage`` JPEG on
  :data:`CAMERA_VIEW_TOPIC`;
- the tracker's detections (``spinners/state``) as ``foxglove.ImageAnnotations`` on
  :data:`DETECTIONS_TOPIC`: outline circle, angle marker, id, status colour.

The derived channels exist only in the view: nothing here publishes on ROS, so
Foxglove's own (protobuf) schemas never reach a rosbag2 recording. Work for a
derived channel is done only while a client subscribes to it.
Units: ns for times, mm and px for positions, rad for angles.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import foxglove
import numpy as np
from foxglove import Channel, Schema
from foxglove.channels import ImageAnnotationsChannel
from foxglove.messages import (
    CircleAnnotation,
    Color,
    ImageAnnotations,
    Point2,
    PointsAnnotation,
    PointsAnnotationType,
    TextAnnotation,
    Timestamp,
)
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from spinner_lab.session.schema import message_definition

CAMERA_VIEW_TOPIC = "/camera/view/compressed"
DETECTIONS_TOPIC = "/camera/view/detections"
STATE_TYPE = "spinner_interfaces/msg/SpinnerStateArray"
IMAGE_TYPE = "sensor_msgs/msg/Image"
COMPRESSED_TYPE = "sensor_msgs/msg/CompressedImage"
# status colour by SpinnerState.STATUS_*: OK green, DEGRADED yellow, COASTING orange, LOST red, REACQUIRED cyan
STATUS_RGBA = {0: (0.1, 0.85, 0.2, 1.0), 1: (0.95, 0.85, 0.1, 1.0), 2: (1.0, 0.55, 0.0, 1.0),
               3: (0.95, 0.1, 0.1, 1.0), 4: (0.1, 0.8, 0.95, 1.0)}


@dataclass(frozen=True)
class ViewOptions:
    """``exclude``: regular expressions of topics not offered as such; ``camera_topics``: topics whose
    images become the JPEG view (the first one seen wins); px_per_mm and the outline radius (mm) to draw
    detections over an image centred on the lab origin, as the tracker's default calibration."""

    exclude: tuple[str, ...] = ("^/camera/image_raw$", "^/camera/image_raw/compressed$")
    camera_topics: tuple[str, ...] = ("/camera/image_raw", "/camera/image_raw/compressed")
    jpeg_quality: int = 80
    px_per_mm: float = 12.0
    spinner_radius_mm: float = 10.0


def absolute(topic: str) -> str:
    """A topic name with its leading slash."""
    return topic if topic.startswith("/") else "/" + topic


def stamped_first(type_name: str, schema_text: str) -> bool:
    """Whether a message's CDR starts with a time (a std_msgs/Header's stamp, or rosgraph_msgs/Clock)."""
    if type_name == "rosgraph_msgs/msg/Clock":
        return True
    for line in schema_text.splitlines():
        field = line.split("#", 1)[0].split()
        if field:
            return field[0] in ("std_msgs/Header", "Header") and len(field) == 2
    return False


def cdr_stamp_ns(data: bytes) -> int:
    """The leading time (int32 s, uint32 ns after the 4-byte CDR encapsulation header) of a message, ns."""
    sec, nsec = struct.unpack_from("<iI" if data[1] & 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


def jpeg_bytes(image: np.ndarray, quality: int) -> bytes:
    """JPEG of a mono8 or BGR8 image."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()


def detection_annotations(states, width_px: int, height_px: int, px_per_mm: float, radius_mm: float,
                          stamp_ns: int) -> ImageAnnotations:
    """Outline, angle marker and id of every spinner of one SpinnerStateArray, over a ``width_px`` x
    ``height_px`` image whose centre sees the lab origin (x right, y up, ``px_per_mm``)."""
    cu, cv = (width_px - 1) / 2.0, (height_px - 1) / 2.0
    ts = Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)
    circles, points, texts = [], [], []
    r_px = radius_mm * px_per_mm
    for s in states.spinners:
        u, v = cu + px_per_mm * s.position_mm.x, cv - px_per_mm * s.position_mm.y
        colour = Color(**dict(zip("rgba", STATUS_RGBA.get(int(s.status), (1.0, 1.0, 1.0, 1.0)), strict=True)))
        circles.append(CircleAnnotation(timestamp=ts, position=Point2(x=u, y=v), diameter=2 * r_px,
                                        thickness=2.0, outline_color=colour))
        tip = Point2(x=u + r_px * math.cos(s.theta_rad), y=v - r_px * math.sin(s.theta_rad))
        points.append(PointsAnnotation(timestamp=ts, type=PointsAnnotationType.LineStrip,
                                       points=[Point2(x=u, y=v), tip], outline_color=colour, thickness=3.0))
        texts.append(TextAnnotation(timestamp=ts, position=Point2(x=u + r_px, y=v - r_px), text=str(s.id),
                                    font_size=14.0, text_color=colour,
                                    background_color=Color(r=0.0, g=0.0, b=0.0, a=0.6)))
    return ImageAnnotations(circles=circles, points=points, texts=texts)


class ViewChannels:
    """The view's channels on one foxglove context (see the module docstring)."""

    def __init__(self, context: foxglove.Context, options: ViewOptions = ViewOptions()) -> None:
        self.context = context
        self.options = options
        self._exclude = [re.compile(p) for p in options.exclude if p]
        self._channels: dict[str, Channel | None] = {}
        self._types: dict[str, str] = {}
        self._stamped: set[str] = set()
        self._store = get_typestore(Stores.ROS2_JAZZY)
        self._registered: set[str] = set()
        self._camera_source: str | None = None
        self._image_size: tuple[int, int] | None = None
        self.camera = Channel(CAMERA_VIEW_TOPIC, message_encoding="cdr", context=context,
                              schema=Schema(name=COMPRESSED_TYPE, encoding="ros2msg",
                                            data=message_definition(COMPRESSED_TYPE).encode()))
        self.detections = ImageAnnotationsChannel(DETECTIONS_TOPIC, context=context)

    def offered(self) -> list[str]:
        """Topics offered as themselves, plus the derived channels."""
        return sorted([t for t, c in self._channels.items() if c is not None] + [CAMERA_VIEW_TOPIC, DETECTIONS_TOPIC])

    def add_topic(self, topic: str, type_name: str, schema_text: str | None = None) -> None:
        """Offer ``topic`` (unless excluded); ``schema_text`` defaults to the installed definition."""
        topic = absolute(topic)
        if topic in self._channels:
            return
        self._types[topic] = type_name
        if any(p.search(topic) for p in self._exclude):
            self._channels[topic] = None
            if type_name in (IMAGE_TYPE, COMPRESSED_TYPE):
                self._stamped.add(topic)
            return
        text = schema_text if schema_text is not None else message_definition(type_name)
        if stamped_first(type_name, text):
            self._stamped.add(topic)
        self._register(type_name, text)
        self._channels[topic] = Channel(topic, message_encoding="cdr", context=self.context,
                                        schema=Schema(name=type_name, encoding="ros2msg", data=text.encode()))

    def wanted_sources(self) -> set[str]:
        """The topics whose messages are needed now: those a client subscribes to, and the sources of
        the subscribed derived channels (the camera for the JPEG view and the detections' image size,
        spinners/state for the detections)."""
        wanted = {t for t, c in self._channels.items() if c is not None and c.has_sinks()}
        if self.camera.has_sinks() or self.detections.has_sinks():
            wanted |= {t for t in self._types if t in self.options.camera_topics}
        if self.detections.has_sinks():
            wanted |= {t for t, ty in self._types.items() if ty == STATE_TYPE and t.endswith("/spinners/state")}
        return wanted

    def stamp_ns(self, topic: str, data: bytes) -> int | None:
        """The header stamp (or clock time) a message of ``topic`` carries, ns; None when it has none."""
        return cdr_stamp_ns(data) if absolute(topic) in self._stamped and len(data) >= 12 else None

    def add_topics(self, topics: Iterable[tuple[str, str, str | None]]) -> None:
        for topic, type_name, schema in topics:
            self.add_topic(topic, type_name, schema)

    def _register(self, type_name: str, schema_text: str) -> None:
        if type_name not in self._registered and type_name.startswith("spinner_interfaces/"):
            self._store.register(get_types_from_msg(schema_text, type_name))
        self._registered.add(type_name)

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One message of ``topic`` (added before): forwarded, and the derived channels it feeds."""
        topic = absolute(topic)
        channel = self._channels.get(topic)
        if channel is not None:
            channel.log(data, log_time=log_time_ns)
        type_name = self._types.get(topic)
        if type_name in (IMAGE_TYPE, COMPRESSED_TYPE) and topic in self.options.camera_topics:
            if self._camera_source is None:
                self._camera_source = topic
            if topic == self._camera_source and (self.camera.has_sinks() or self._image_size is None):
                self._camera(type_name, data, log_time_ns)
        elif type_name == STATE_TYPE and topic.endswith("/spinners/state") and self.detections.has_sinks() \
                and self._image_size is not None:
            self._register(type_name, message_definition(type_name))
            msg = self._store.deserialize_cdr(data, STATE_TYPE)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            w, h = self._image_size
            o = self.options
            self.detections.log(detection_annotations(msg, w, h, o.px_per_mm, o.spinner_radius_mm, stamp),
                                log_time=log_time_ns)

    def _camera(self, type_name: str, data: bytes, log_time_ns: int) -> None:
        msg = self._store.deserialize_cdr(data, type_name)
        if type_name == IMAGE_TYPE:
            if msg.encoding not in ("mono8", "8UC1", "bgr8"):
                return
            channels = 3 if msg.encoding == "bgr8" else 1
            image = np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.step)[:, : msg.width * channels]
            image = image.reshape(msg.height, msg.width, channels) if channels == 3 else image
        else:
            image = cv2.imdecode(np.asarray(msg.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
            if image is None:
                return
        self._image_size = (int(image.shape[1]), int(image.shape[0]))
        if not self.camera.has_sinks():
            return
        Compressed = self._store.types[COMPRESSED_TYPE]
        out = Compressed(header=msg.header, format="jpeg",
                         data=np.frombuffer(jpeg_bytes(image, self.options.jpeg_quality), dtype=np.uint8))
        self.camera.log(bytes(self._store.serialize_cdr(out, COMPRESSED_TYPE)), log_time=log_time_ns)
