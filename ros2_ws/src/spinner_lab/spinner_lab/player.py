"""Player node: publishes a recorded session with its recorded timing.

Thin: the schedule is :class:`spinner_lab.playback.PlaybackClock`, the storage
:class:`spinner_lab.session.SessionReader`. Messages are published as the recorded
CDR bytes on a monotonic schedule; latched (transient_local) topics are published
transient_local. Services ``~/pause``, ``~/resume``, ``~/toggle_paused``
(std_srvs/Trigger); optional ``clock`` (rosgraph_msgs/Clock) publishing.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from spinner_common.node_utils import split_ros_args
from std_srvs.srv import Trigger

from spinner_lab.playback import PlaybackClock, TopicSelection, parse_remap, select
from spinner_lab.recorder import message_class
from spinner_lab.ros_qos import to_rclpy
from spinner_lab.session import SessionReader, TopicInfo, adapt_playback_qos
from spinner_lab.session_options import add_player_arguments

NODE_NAME = "player"

MATCH_SETTLE_S = 1.0
"""Wall seconds the player still waits once every topic has a subscriber (``--wait-for-subscribers``): DDS
matches the two ends of a topic apart, and a subscriber that has not yet matched the player's writer
loses what is published meanwhile (the first two frames of a replay, seen on a loaded machine)."""


class PlayerNode(Node):
    """Publishers for the recorded topics, pause/resume services and the optional clock."""

    def __init__(self, topics: dict[str, TopicInfo], selection: TopicSelection, clock_hz: float) -> None:
        super().__init__(NODE_NAME)
        self.publishers_by_topic = {}
        for name, info in sorted(topics.items()):
            if not selection.wants(name):
                continue
            try:
                msg_type = message_class(info.type)
            except (ImportError, AttributeError) as exc:
                self.get_logger().warning(f"not playing {name}: type {info.type} is not available ({exc})")
                continue
            qos = to_rclpy(adapt_playback_qos(list(info.offered_qos_profiles)))
            self.publishers_by_topic[name] = self.create_publisher(msg_type, selection.target(name), qos)
        self.clock: PlaybackClock | None = None
        self.start_paused = False
        self._clock_pub = self.create_publisher(Clock, "/clock", 10) if clock_hz > 0 else None
        self.clock_period_s = 1.0 / clock_hz if clock_hz > 0 else float("inf")
        self.next_clock_s = 0.0
        self.create_service(Trigger, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/resume", self._on_resume)
        self.create_service(Trigger, "~/toggle_paused", self._on_toggle)

    def _reply(self, response: Trigger.Response) -> Trigger.Response:
        paused = self.clock.paused if self.clock else self.start_paused
        response.success = True
        response.message = "paused" if paused else "playing"
        return response

    def _on_pause(self, _request, response):
        if self.clock:
            self.clock.pause()
        else:
            self.start_paused = True
        return self._reply(response)

    def _on_resume(self, _request, response):
        if self.clock:
            self.clock.resume()
        self.start_paused = False
        return self._reply(response)

    def _on_toggle(self, request, response):
        paused = self.clock.paused if self.clock else self.start_paused
        return self._on_resume(request, response) if paused else self._on_pause(request, response)

    def all_matched(self) -> bool:
        """Whether every topic's publisher has at least one subscription."""
        return all(p.get_subscription_count() > 0 for p in self.publishers_by_topic.values())

    def publish_clock(self) -> None:
        if self._clock_pub is not None and self.clock is not None:
            msg = Clock()
            sec, nsec = divmod(self.clock.playback_time_ns(), 1_000_000_000)
            msg.clock.sec, msg.clock.nanosec = sec, nsec
            self._clock_pub.publish(msg)


def _spin_until(node: PlayerNode, log_time_ns: int) -> bool:
    """Serve services and the clock until the message of ``log_time_ns`` is due; False on shutdown."""
    while rclpy.ok():
        wait = node.clock.wait_s(log_time_ns) if node.clock else 0.0
        if wait <= 0:
            return True
        now = time.monotonic()
        if now >= node.next_clock_s:
            node.publish_clock()
            node.next_clock_s = now + node.clock_period_s
        timeout = min(wait, node.next_clock_s - now, 0.05)
        if timeout > 0.002:
            rclpy.spin_once(node, timeout_sec=timeout - 0.001)
        else:
            time.sleep(max(0.0, timeout))
    return False


def run_player(args: argparse.Namespace, ros_args: list[str] | None = None) -> int:
    """Play the session; returns the exit code (0 at the end, 130 on Ctrl-C)."""
    selection = TopicSelection(frozenset(args.topics), frozenset(args.exclude), parse_remap(args.remap))
    if args.start_offset < 0:
        raise ValueError(f"--start-offset: must be >= 0, got {args.start_offset}")
    warned: list[str] = []
    reader = SessionReader(args.session, on_warning=lambda w: (warned.append(w), print(f"player: warning: {w}",
                                                                                        file=sys.stderr)))
    topics = reader.topics()
    unknown = (selection.topics | selection.exclude) - set(topics)
    if unknown:
        raise ValueError(f"topics not in {args.session}: {', '.join(sorted(unknown))}")
    latched = frozenset(name for name, t in topics.items()
                        if t.offered_qos_profiles and all(q.durability == "transient_local"
                                                          for q in t.offered_qos_profiles))
    start_ns, end_ns = reader.time_range_ns()
    first_ns = start_ns + int(args.start_offset * 1e9)
    rclpy.init(args=ros_args)
    node = PlayerNode(topics, selection, args.clock)
    node.start_paused = args.start_paused
    published = 0
    try:
        delay_end = time.monotonic() + args.delay_s
        while rclpy.ok() and (time.monotonic() < delay_end or node.start_paused):
            rclpy.spin_once(node, timeout_sec=0.02)
        wait_end = time.monotonic() + args.wait_for_subscribers
        while rclpy.ok() and time.monotonic() < wait_end and not node.all_matched():
            rclpy.spin_once(node, timeout_sec=0.02)
        settle_end = time.monotonic() + (MATCH_SETTLE_S if args.wait_for_subscribers > 0 else 0.0)
        while rclpy.ok() and time.monotonic() < settle_end:
            rclpy.spin_once(node, timeout_sec=0.02)
        while rclpy.ok():
            node.clock = PlaybackClock(first_ns, args.rate)
            published_before = published
            for message in select(reader.messages(), selection, first_ns, latched):
                publisher = node.publishers_by_topic.get(message.topic)
                if publisher is None:
                    continue
                if not _spin_until(node, message.log_time_ns):
                    break
                publisher.publish(message.data)
                published += 1
            if not args.loop or published == published_before:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    print(f"player: published {published} messages of {args.session} "
          f"({(end_ns - first_ns) * 1e-9:.3f} s of recording)", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console script ``player``: options as ``spinner-lab replay``, then ``--ros-args ...``."""
    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="player", description=__doc__.splitlines()[0])
    add_player_arguments(parser)
    args = parser.parse_args(own)
    try:
        return run_player(args, ["player", *ros_args])
    except (ValueError, FileNotFoundError) as exc:
        print(f"player: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
