"""view_bridge node: the running graph as a Foxglove WebSocket server (foxglove-sdk).

Offers every topic of the graph (``ros2msg`` schema + ``cdr``, found by discovery
every ``discovery_period_s``), the camera as JPEG with the tracker's detections
drawn over it (:mod:`spinner_lab.live.view_channels`), the shaker's set point as
the parameters ``shaker/frequency_hz``, ``shaker/gamma_g``, ``shaker/ramp_time_s``
(a change calls the validated ``shaker/set_drive``; a refusal is sent to the
viewer as an error status with the shaker's reason and the values stay), the
services ``shaker/stop`` and ``shaker/reset_fault``, and the graph's time: the
latest stamp of the messages shown (sim time when simulated; the node itself runs on
wall time and so does not follow the fast ``/clock``); topics faster than ``max_rate_hz`` are thinned for the view.
WebSocket subprotocol ``foxglove.sdk.v1``; loopback by default, no authentication.
The node subscribes a ROS topic only while a viewer subscribes to a channel that
needs it (nothing while nobody watches), best-effort, so a slow viewer never holds
up a publisher or the recorder; it publishes nothing on ROS.
"""

from __future__ import annotations

import math
import os
import threading
import time
from typing import Any

import foxglove
from foxglove import Schema
from foxglove.websocket import (
    Capability,
    MessageSchema,
    Parameter,
    ParameterType,
    Service,
    ServiceSchema,
    StatusLevel,
)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from spinner_common.node_utils import declare_parameters, end_process, run_node
from std_srvs.srv import Trigger

from spinner_interfaces.msg import ShakerState
from spinner_interfaces.srv import SetDrive
from spinner_lab.live.node_params import BRIDGE_PARAMS
from spinner_lab.live.view_channels import ViewChannels, ViewOptions, absolute
from spinner_lab.recorder import message_class
from spinner_lab.session.schema import share_dirs

SERVICE_TIMEOUT_S = 5.0
DRIVE_PARAMETERS = ("shaker/frequency_hz", "shaker/gamma_g", "shaker/ramp_time_s")
FORWARDED_SERVICES = {"shaker/stop": Trigger, "shaker/reset_fault": Trigger}


def service_definition(type_name: str) -> tuple[str, str]:
    """(request, response) .msg texts of an installed ``pkg/srv/Type``."""
    pkg, _, name = type_name.split("/")
    for share in share_dirs():
        path = share / pkg / "srv" / f"{name}.srv"
        if path.is_file():
            request, _, response = path.read_text(encoding="utf-8").partition("\n---")
            return request, response.lstrip("\n")
    raise FileNotFoundError(f"no {name}.srv of package {pkg!r} installed")


def wait_future(future, timeout_s: float):
    """The result of an rclpy future completed by the spinning thread (TimeoutError after ``timeout_s``)."""
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(timeout_s):
        future.cancel()
        raise TimeoutError(f"no answer within {timeout_s:.0f} s")
    return future.result()


class DriveParameters(foxglove.websocket.ServerListener):
    """The shaker's set point as viewer parameters; changes go through ``shaker/set_drive``."""

    def __init__(self, node: BridgeNode) -> None:
        self.node = node
        self.refusals: list[str] = []  # sent by the node's thread: the server cannot be called from its callbacks
        self.subscriptions_changed = threading.Event()  # the node's thread (re)subscribes its ROS topics

    def on_subscribe(self, client, channel) -> None:
        self.subscriptions_changed.set()

    def on_unsubscribe(self, client, channel) -> None:
        self.subscriptions_changed.set()

    def values(self) -> list[Parameter]:
        v = self.node.drive
        return [Parameter(n, value=float(v[n]), type=ParameterType.Float64) for n in DRIVE_PARAMETERS]

    def on_get_parameters(self, client, param_names: list[str], request_id: str | None = None) -> list[Parameter]:
        self.node.want_drive = True
        return [p for p in self.values() if not param_names or p.name in param_names]

    def on_parameters_subscribe(self, param_names: list[str]) -> None:
        self.node.want_drive = True

    def on_set_parameters(self, client, parameters: list[Parameter], request_id: str | None = None) -> list[Parameter]:
        self.node.want_drive = True
        changes: dict[str, float] = {}
        problem = None
        for p in parameters:
            value = p.get_value()
            if p.name not in DRIVE_PARAMETERS:
                problem = f"{p.name}: not a parameter of this view (parameters: {', '.join(DRIVE_PARAMETERS)})"
            elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                problem = f"{p.name}: expected a finite number, got {value!r}"
            else:
                changes[p.name] = float(value)
        if problem is None and changes:
            problem = self.node.set_drive(changes)
        if problem is not None:
            self.refusals.append(f"refused: {problem}")
        return self.values()


class BridgeNode(Node):
    """Thin ROS side of the view: discovery, raw subscriptions, service calls."""

    def __init__(self) -> None:
        super().__init__("view_bridge")
        v = self.v = declare_parameters(self, BRIDGE_PARAMS)
        if self.get_parameter("use_sim_time").value:  # the messages' stamps give the run's time
            self.set_parameters([RosParameter("use_sim_time", RosParameter.Type.BOOL, False)])
        self.time_ns = 0
        os.nice(v["nice"])  # the view yields the CPU to the recorder and the measuring nodes
        self.view = ViewChannels(foxglove.Context(), ViewOptions(
            exclude=tuple(v["exclude"]), camera_topics=(absolute(v["camera_topic"]),),
            jpeg_quality=v["jpeg_quality"], px_per_mm=v["px_per_mm"], spinner_radius_mm=v["spinner_radius_mm"]))
        self.drive: dict[str, float] = {"shaker/frequency_hz": math.nan, "shaker/gamma_g": math.nan,
                                        "shaker/ramp_time_s": 0.0}
        self.set_drive_client = self.create_client(SetDrive, "shaker/set_drive")
        self.listener = DriveParameters(self)
        self.server = foxglove.start_server(
            name="spinner-lab", host=v["host"], port=v["port"], context=self.view.context,
            capabilities=[Capability.Parameters, Capability.Services, Capability.Time],
            server_listener=self.listener, supported_encodings=["cdr"], services=self._forwarded_services())
        self._types: dict[str, type | None] = {}
        self._subs: dict[str, Any] = {}
        self.failures = 0
        self.thinned = 0
        self._last_forward: dict[str, float] = {}
        self._min_interval_s = 1.0 / v["max_rate_hz"]
        self.best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.want_drive = False  # shaker/state is followed once a viewer asks for the parameters
        self.drive_known = threading.Event()
        self._drive_sub = None
        self.create_timer(v["discovery_period_s"], self.discover)
        self.create_timer(0.1, self.tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.discover()
        self.get_logger().info(f"Foxglove view at {self.url} (subprotocol foxglove.sdk.v1)")

    @property
    def url(self) -> str:
        return f"ws://{self.v['host']}:{self.server.port}"

    def _forwarded_services(self) -> list[Service]:
        out = []
        for name, srv_type in FORWARDED_SERVICES.items():
            type_name = f"{srv_type.__module__.split('.')[0]}/srv/{srv_type.__name__}"
            request, response = service_definition(type_name)
            client = self.create_client(srv_type, name)

            def handler(req, client=client, srv_type=srv_type) -> bytes:
                if not client.service_is_ready():
                    raise RuntimeError(f"{client.srv_name} is not available")
                answer = wait_future(client.call_async(deserialize_message(req.payload, srv_type.Request)),
                                     SERVICE_TIMEOUT_S)
                return serialize_message(answer)

            schema = ServiceSchema(
                type_name,
                request=MessageSchema(encoding="cdr", schema=Schema(
                    name=f"{type_name}_Request", encoding="ros2msg", data=request.encode())),
                response=MessageSchema(encoding="cdr", schema=Schema(
                    name=f"{type_name}_Response", encoding="ros2msg", data=response.encode())))
            out.append(Service(absolute(name), schema=schema, handler=handler))
        return out

    def discover(self) -> None:
        """Offer every new topic that has a publisher (its ROS subscription waits for a viewer)."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._types or len(types) != 1 or not self.get_publishers_info_by_topic(topic):
                continue
            type_name = types[0]
            try:
                self._types[topic] = message_class(type_name)
                self.view.add_topic(topic, type_name)
            except (ImportError, AttributeError, FileNotFoundError, ValueError) as exc:
                self.get_logger().warning(f"not offering {topic}: type {type_name} unavailable ({exc})")
                self._types[topic] = None
        self.listener.subscriptions_changed.set()

    def _follow_viewers(self) -> None:
        """Subscribe the ROS topics the viewers' subscriptions need, and only those."""
        wanted = {t for t in self.view.wanted_sources() if self._types.get(t) is not None}
        for topic in set(self._subs) - wanted:
            self.destroy_subscription(self._subs.pop(topic))
        for topic in wanted - set(self._subs):
            self._subs[topic] = self.create_subscription(
                self._types[topic], topic, lambda data, t=topic: self.forward(t, data), self.best_effort, raw=True)
        if self.want_drive and self._drive_sub is None:
            self._drive_sub = self.create_subscription(ShakerState, "shaker/state", self.on_shaker_state,
                                                       self.best_effort)

    def forward(self, topic: str, data: bytes) -> None:
        """One raw message to the view (at most ``max_rate_hz`` per topic); a message the view cannot use is
        logged, never fatal to the run."""
        wall = time.monotonic()
        if wall - self._last_forward.get(topic, -math.inf) < self._min_interval_s:
            self.thinned += 1
            return
        self._last_forward[topic] = wall
        try:
            stamp = self.view.stamp_ns(topic, data)
            if stamp is not None and stamp > self.time_ns:
                self.time_ns = stamp
            self.view.log(topic, data, stamp if stamp is not None else self.time_ns or time.time_ns())
        except Exception as exc:  # the view must not stop a recording run
            self.failures += 1
            self.get_logger().error(f"view: {topic}: {type(exc).__name__}: {exc}", throttle_duration_sec=10.0)

    def tick(self) -> None:
        """Every 0.1 s of wall time: follow the viewers, send the graph's time and any refusal."""
        if self.listener.subscriptions_changed.is_set() or (self.want_drive and self._drive_sub is None):
            self.listener.subscriptions_changed.clear()
            self._follow_viewers()
        if self.time_ns > 0:
            self.server.broadcast_time(self.time_ns)
        while self.listener.refusals:
            self.server.publish_status(self.listener.refusals.pop(0), StatusLevel.Error, id="shaker/set_drive")

    def on_shaker_state(self, msg: ShakerState) -> None:
        new = {"shaker/frequency_hz": msg.frequency_hz, "shaker/gamma_g": msg.gamma_target_g}
        self.drive_known.set()
        if any(new[k] != self.drive[k] for k in new):
            self.drive.update(new)
            self.server.publish_parameter_values(self.listener.values())

    def set_drive(self, changes: dict[str, float]) -> str | None:
        """Request the set point with ``changes``; None when accepted, else why not."""
        self.want_drive = True
        self.drive_known.wait(SERVICE_TIMEOUT_S)  # the first shaker/state after subscribing
        wanted = {**self.drive, **changes}
        if not self.set_drive_client.service_is_ready():
            return "shaker/set_drive is not available (is the shaker node running?)"
        if math.isnan(wanted["shaker/frequency_hz"]) or math.isnan(wanted["shaker/gamma_g"]):
            return "the shaker's current set point is not known yet (no shaker/state received)"
        req = SetDrive.Request(frequency_hz=wanted["shaker/frequency_hz"], gamma_g=wanted["shaker/gamma_g"],
                               ramp_time_s=wanted["shaker/ramp_time_s"])
        try:
            answer = wait_future(self.set_drive_client.call_async(req), SERVICE_TIMEOUT_S)
        except TimeoutError as exc:
            return f"shaker/set_drive: {exc}"
        if not answer.accepted:
            return f"shaker/set_drive: {answer.reason}"
        self.drive.update(wanted)
        return None

    def close(self) -> None:
        self.server.stop()


def main(args: list[str] | None = None) -> None:
    """Console script ``view_bridge`` (``ros2 run spinner_lab view_bridge``)."""
    end_process(run_node(BridgeNode, "view_bridge", args))


if __name__ == "__main__":
    main()
