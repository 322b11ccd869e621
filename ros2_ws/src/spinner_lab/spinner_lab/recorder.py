"""Recorder node: every (selected) topic, raw CDR, into a rosbag2-compatible session.

Thin: subscriptions and diagnostics here; storage in :mod:`spinner_lab.session`.
Topics are discovered by polling the graph; each subscription's QoS is adapted to
its publishers as rosbag2 does. log_time = receive time (node clock time with
use_sim_time), publish_time = the source timestamp. Drops (the writer more than
``--max-queue-s`` behind, DDS message-lost events) are counted per topic, published on
``diagnostics`` at 1 Hz and stored in metadata.yaml ``custom_data``. With simulated time the recorder
also publishes ``recorder/progress`` (spinner_interfaces/RecorderProgress: the latest ``/clock`` it has
written, and its messages written per topic), on which the simulator holds its clock (back-pressure)
and the run waits for the recording to be complete before it stops the nodes. The session
directory holds the recorder's lock while it records. Stops cleanly on SIGINT/SIGTERM; stops with a
clear error (exit code 1) when writing fails, leaving a recoverable file.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import signal
import struct
import sys
import time
from pathlib import Path

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from spinner_common.lifeline import die_with_supervisor
from spinner_common.node_utils import split_ros_args

from spinner_interfaces.msg import RecorderProgress
from spinner_lab import __version__
from spinner_lab.isolation import WALL_CLOCK_TOPICS
from spinner_lab.ros_qos import from_rclpy, to_rclpy
from spinner_lab.session import RUN_RECORD, QueuedWriter, SessionWriter, TopicInfo, adapt_subscription_qos
from spinner_lab.session.queued_writer import check_queue_bounds
from spinner_lab.session.schema import message_definition, type_hash
from spinner_lab.session_options import add_recorder_arguments

NODE_NAME = "recorder"

PROGRESS_TOPIC = "recorder/progress"
PROGRESS_PERIOD_S = 0.01
"""Wall seconds between two checks for progress to publish (it is published only when it changed)."""

MARKS_TOPIC = "/plan/events"
"""The plan's marks (std_msgs/String, one JSON object each); a mark holding ``mcap_metadata: {name, data}``
is also written as an MCAP metadata record of that name (a plan step's settings and result)."""


def mark_metadata(data: bytes) -> tuple[str, dict[str, str]] | None:
    """The (name, data) of the MCAP metadata record a raw plan mark asks for, or None."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    try:
        meta = json.loads(deserialize_message(data, String).data)["mcap_metadata"]
        return str(meta["name"]), {str(k): str(v) for k, v in meta["data"].items()}
    except (ValueError, KeyError, TypeError, AttributeError):
        return None


def message_class(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Type`` (ImportError/AttributeError if not built)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def compile_excludes(patterns: list[str]) -> list[re.Pattern]:
    """The --exclude regular expressions (empty ones ignored); ValueError naming a bad one."""
    compiled = []
    for pattern in patterns:
        if not pattern:
            continue
        try:
            compiled.append(re.compile(pattern))
        except re.error as exc:
            raise ValueError(f"--exclude: {pattern!r} is not a regular expression ({exc})") from exc
    return compiled


class ClockWritten:
    """The latest ``/clock`` the session writer has written (ns of simulated time; 0 before the first)."""

    def __init__(self) -> None:
        self.ns = 0

    def on_written(self, topic: str, data: bytes) -> None:
        """QueuedWriter's hook (writer thread): read the stamp of a written rosgraph_msgs/Clock (raw CDR)."""
        if topic == "/clock" and len(data) >= 12:
            endian = "<" if data[1] & 1 else ">"  # the CDR encapsulation: 0x0001 little-, 0x0000 big-endian
            sec, nanosec = struct.unpack_from(f"{endian}iI", data, 4)
            self.ns = max(self.ns, sec * 1_000_000_000 + nanosec)


class RecorderNode(Node):
    """Subscribes to the selected topics and hands raw messages to a QueuedWriter."""

    def __init__(self, writer: QueuedWriter, topics: list[str], exclude: list[str], depth: int,
                 discovery_period_s: float, clock_written: ClockWritten | None = None) -> None:
        super().__init__(NODE_NAME)
        self._writer = writer
        # ROS parameters (e.g. from a --params-file) override the command-line lists when set
        topics = self._string_list_parameter("topics", topics)
        exclude = self._string_list_parameter("exclude", exclude)
        self._wanted = {self._absolute(t) for t in topics if t}
        self._exclude = compile_excludes(exclude)
        self._depth = depth
        self._recorded: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        # wall-clock timers: with use_sim_time the recorder must discover topics before the clock starts
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(discovery_period_s, self._discover, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self._clock_written = clock_written
        self._last_progress: tuple | None = None
        self.data_received = 0
        """Messages received on topics other than the wall-clock beats (:data:`WALL_CLOCK_TOPICS`)."""
        if self._use_sim_time and clock_written is not None:
            self._progress_pub = self.create_publisher(RecorderProgress, PROGRESS_TOPIC, 10)
            self.create_timer(PROGRESS_PERIOD_S, self._publish_progress, clock=steady)
        self._discover()

    def _string_list_parameter(self, name: str, default: list[str]) -> list[str]:
        value = self.declare_parameter(name, list(default) if default else Parameter.Type.STRING_ARRAY).value
        return list(value or [])

    def _absolute(self, topic: str) -> str:
        return topic if topic.startswith("/") else self.resolve_topic_name(topic)

    def _wants(self, topic: str) -> bool:
        if topic == self._absolute(PROGRESS_TOPIC):
            return False  # its own bookkeeping: recording it would change what it reports
        if self._wanted:
            return topic in self._wanted
        return not any(e.search(topic) for e in self._exclude)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._skipped or not self._wants(topic):
                continue
            if len(types) != 1:
                self._skip(topic, f"it has several types {types}")
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # wait for a publisher: its QoS decides ours
            self._subscribe(topic, types[0], publishers)

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f"not recording {topic}: {reason}")

    def _subscribe(self, topic: str, type_name: str, publishers: list) -> None:
        try:
            msg_type = message_class(type_name)
            schema = message_definition(type_name)
        except (ImportError, AttributeError, FileNotFoundError, ValueError) as exc:
            self._skip(topic, f"type {type_name} is not available here ({exc})")
            return
        offered = [from_rclpy(p.qos_profile) for p in publishers]
        hashes = {str(p.topic_type_hash) for p in publishers} - {"", "None"}
        info = TopicInfo(name=topic, type=type_name, offered_qos_profiles=tuple(offered),
                         type_description_hash=sorted(hashes)[0] if hashes else type_hash(type_name))
        self._writer.add_topic(info, schema)
        qos = to_rclpy(adapt_subscription_qos(offered, self._depth))

        def on_message(data: bytes, msg_info: dict) -> None:
            # receive time on the node clock; with sim time, before the first clock message
            # (the clock reads 0) the wall receive time stands in, so no message is logged at 1970
            log_ns = self.get_clock().now().nanoseconds if self._use_sim_time else 0
            if log_ns == 0:
                log_ns = msg_info["received_timestamp"]
            self._writer.submit(topic, data, log_ns, msg_info["source_timestamp"])
            if topic not in WALL_CLOCK_TOPICS:
                self.data_received += 1
            if topic == MARKS_TOPIC and (record := mark_metadata(data)) is not None:
                self._writer.add_session_record(*record)

        def on_lost(status) -> None:
            self._writer.count_drop(topic, int(status.total_count_change))

        self._recorded[topic] = self.create_subscription(
            msg_type, topic, on_message, qos, raw=True,
            event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost),
        )
        self.get_logger().info(f"recording {topic} [{type_name}] {qos.reliability.name}/{qos.durability.name}")

    def _publish_progress(self) -> None:
        """Publish what has been written, when it changed (the simulator's back-pressure, the run's drain)."""
        written, queued = self._writer.written_by_topic()
        state = (self._clock_written.ns, tuple(sorted(written.items())), queued)
        if state == self._last_progress:
            return
        self._last_progress = state
        msg = RecorderProgress(topics=[t for t, _ in state[1]], written=[n for _, n in state[1]], queued=queued,
                               dropped=sum(self._writer.stats().dropped.values()))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.clock_written.sec, msg.clock_written.nanosec = divmod(self._clock_written.ns, 1_000_000_000)
        self._progress_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        stats = self._writer.stats()
        n_dropped = sum(stats.dropped.values())
        status = DiagnosticStatus(name=f"{self.get_name()}: recording", hardware_id=str(self._writer.writer.bag_dir))
        if stats.error:
            status.level, status.message = DiagnosticStatus.ERROR, stats.error
        elif n_dropped:
            status.level, status.message = DiagnosticStatus.WARN, f"{n_dropped} messages dropped"
        else:
            status.level, status.message = DiagnosticStatus.OK, "recording"
        values = {"topics": len(self._recorded), "messages_written": stats.messages_written,
                  "bytes_written": stats.bytes_written, "queued_bytes": stats.queued_bytes,
                  "queued_s": f"{stats.queued_s:.3f}", "peak_queued_bytes": stats.peak_queued_bytes,
                  "dropped_messages": n_dropped}
        values.update({f"dropped{t}": n for t, n in sorted(stats.dropped.items())})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


DRAIN_QUIET_S = 0.2
DRAIN_MAX_S = 2.0


def drain(node: RecorderNode) -> None:
    """On a stop: take what DDS has already delivered, until no data message (wall-clock beats such as the
    heartbeat and the diagnostics do not count) came for :data:`DRAIN_QUIET_S` (at most :data:`DRAIN_MAX_S`),
    so that the last messages of nodes stopped just before are kept."""
    end = time.monotonic() + DRAIN_MAX_S
    last, quiet_since = node.data_received, time.monotonic()
    while time.monotonic() < end and time.monotonic() - quiet_since < DRAIN_QUIET_S:
        rclpy.spin_once(node, timeout_sec=0.02)
        if node.data_received != last:
            last, quiet_since = node.data_received, time.monotonic()


def run_recorder(args: argparse.Namespace, ros_args: list[str] | None = None) -> int:
    """Record until the duration ends, a signal arrives, or writing fails; returns the exit code."""
    compile_excludes(args.exclude)
    run_description = ""
    if args.run_description is not None:
        try:
            run_description = args.run_description.read_text(encoding="utf-8")
            yaml.safe_load(run_description)
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"--run-description {args.run_description}: not a readable YAML file ({exc})") from exc
    max_queue_bytes = int(args.max_queue_mb * 2**20)
    check_queue_bounds(args.max_queue_s, max_queue_bytes)
    try:
        session = SessionWriter(
            args.out,
            max_file_size_bytes=int(args.max_file_size_mb * 2**20),
            max_file_duration_s=args.max_file_duration_s,
            flush_interval_s=args.flush_interval_s,
            compression=args.compression,
            zstd_level=args.zstd_level,
        )
    except FileExistsError:
        raise
    except OSError as exc:
        raise ValueError(f"--out {args.out}: cannot start the session ({exc.strerror or exc})") from exc
    parameters = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()
                  if isinstance(v, str | int | float | list | Path | type(None)) and k != "verb"}
    session.add_session_record(RUN_RECORD, {
        "run_description": run_description,
        "software_version": f"spinner_lab {__version__}",
        "recorder_parameters": yaml.safe_dump(parameters, sort_keys=True),
        "command_line": " ".join(sys.argv),
    })
    clock_written = ClockWritten()
    writer = QueuedWriter(session, max_queue_s=args.max_queue_s, max_queue_bytes=max_queue_bytes,
                          on_written=clock_written.on_written)
    ros_args = list(ros_args or ["recorder"])
    if args.use_sim_time:
        ros_args += ["--ros-args", "-p", "use_sim_time:=true"]
    stop: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = RecorderNode(writer, args.topics, args.exclude, args.depth, args.discovery_period_s, clock_written)
        node.get_logger().info(f"recording to {args.out}")
        deadline = time.monotonic() + args.duration_s if args.duration_s > 0 else float("inf")
        while rclpy.ok() and not writer.error and not stop and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if stop and rclpy.ok() and not writer.error:
            drain(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        stats = writer.close()
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if stats.error:
        print(f"recorder: error: {stats.error}; recording stopped. "
              f"`spinner-lab recover {args.out}` keeps what was written", file=sys.stderr)
        return 1
    print(f"recorder: {stats.messages_written} messages ({stats.bytes_written / 2**20:.1f} MiB), "
          f"{sum(stats.dropped.values())} dropped, in {args.out}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console script ``recorder``: options as ``spinner-lab record``, then ``--ros-args ...``."""
    die_with_supervisor()  # started by a run: end with it (spinner_common.lifeline)
    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="recorder", description=__doc__.splitlines()[0])
    add_recorder_arguments(parser)
    args = parser.parse_args(own)
    try:
        return run_recorder(args, ["recorder", *ros_args])
    except (ValueError, FileExistsError) as exc:
        print(f"recorder: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
