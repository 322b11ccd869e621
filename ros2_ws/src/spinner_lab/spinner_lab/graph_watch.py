"""The run's own eyes on its ROS graph: the discovery probe and the supervisor's node.

:func:`probe_domain` joins a domain for a short while (its own rclpy context) and
lists the nodes it finds, for :func:`spinner_lab.isolation.choose_graph`.

:class:`RunMonitor` is the supervisor's node ``run_supervisor`` on the run's domain:

- progress: the simulated time from ``/clock``; on hardware the wall clock from the shaker's first
  ``shaker/state`` (its DAQ runs: the nodes' start-up does not eat the hold);
- in simulation, the recorder's ``recorder/progress``: :meth:`RunMonitor.wait_recorded` tells when
  everything published up to the clock's end is in the session (the run's drain before its stop);
- the shaker heartbeat: ``shaker/heartbeat`` (std_msgs/Empty) every
  :data:`HEARTBEAT_PERIOD_S` from a thread, for as long as the supervisor's main
  loop has run within :data:`LIVENESS_S` (or the run is stopping), so that a dead
  or hung supervisor silences it and the shaker cuts its drive;
- the graph watch, once a second: a publisher on a recorded topic from a node that
  is not one of the run's (or a second node with a run node's name) is flagged
  when seen twice in a row (a node of the run may briefly show without its name
  while it starts), reported on ``diagnostics`` (ERROR, naming topic and node) and
  kept for the session (:meth:`RunMonitor.foreign`). The ROS infrastructure topics
  that every node publishes (``/rosout``, ``/parameter_events``) are not watched;
  other nodes are listed as ``foreign_nodes``.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from spinner_common.node_utils import DIAG_ERROR, DIAG_OK, diagnostic_status, ns_to_stamp, stamp_to_ns
from std_msgs.msg import Empty, Header

from spinner_interfaces.msg import RecorderProgress, ShakerState
from spinner_lab.isolation import (
    FOLLOWERS,
    MONITOR_NODE,
    WALL_CLOCK_TOPICS,
    ForeignPublisher,
    RunGraph,
    SeenNode,
    participants_here,
    ros_environment,
)

PROBE_NODE = "spinner_lab_domain_probe"
PROBE_S = 3.0
"""Seconds the probe listens on a candidate domain of ``auto`` before calling it empty (localhost
discovery took 0.25-2.2 s here with the load average at 9 on 2 cores, ~0.2 s idle)."""
PROBE_NAMED_S = 5.0
"""Seconds the probe listens on a domain the run description (or the environment) names: a lab
graph missed there would share the rig."""
PROBE_NAMES_S = 2.0
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""What rmw reports as the node of an endpoint whose node is not known (yet, or not a ROS node)."""

HEARTBEAT_PERIOD_S = 0.05
"""Wall seconds between two shaker heartbeats."""

LIVENESS_S = 1.0
"""The heartbeat stops when the supervisor's main loop has not run for this long (wall s)."""

INFRASTRUCTURE_TOPICS = frozenset({"/rosout", "/parameter_events"})


def _init_context(domain_id: int) -> Context:
    context = Context()
    rclpy.init(args=[], context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    return context


def probe_domain(graph: RunGraph, duration_s: float | None = None) -> list[SeenNode]:
    """The nodes seen on ``graph``'s domain within ``duration_s`` (sooner if any shows), with their endpoints.

    ``duration_s`` defaults to :data:`PROBE_S` for a domain ``auto`` tries, :data:`PROBE_NAMED_S` otherwise.

    A publisher whose node has not been named yet (node names travel apart from endpoints)
    counts as seen too; once anything shows, the names get up to :data:`PROBE_NAMES_S` more.
    With localhost discovery, a domain on which no participant of this machine has its port bound
    (:func:`spinner_lab.isolation.participants_here`) is empty at once: nothing to wait for.
    """
    if graph.discovery_range == "localhost" and not graph.static_peers and participants_here(graph.domain_id) == 0:
        return []
    with ros_environment(graph):  # the discovery range and peers are read at init
        context = _init_context(graph.domain_id)
    node = rclpy.create_node(PROBE_NODE, context=context, enable_rosout=False, start_parameter_services=False)
    try:
        if duration_s is None:
            duration_s = PROBE_S if graph.chosen == "auto" else PROBE_NAMED_S
        end = time.monotonic() + duration_s
        seen = _seen(node)
        while not seen and time.monotonic() < end:
            time.sleep(0.05)
            seen = _seen(node)
        end = time.monotonic() + PROBE_NAMES_S
        while seen and any(n.name.endswith(UNKNOWN_NODE) for n in seen) and time.monotonic() < end:
            time.sleep(0.1)
            seen = _seen(node)
        return seen
    finally:
        node.destroy_node()
        context.try_shutdown()


def _seen(node) -> list[SeenNode]:
    """Every other node on the domain, with the topics it publishes and the services it serves."""
    publishes: dict[str, list[str]] = {}
    for name, ns in node.get_node_names_and_namespaces():
        if name != PROBE_NODE:
            publishes.setdefault(full_name(name, ns), [])
    for topic, _types in node.get_topic_names_and_types():
        for info in node.get_publishers_info_by_topic(topic):
            if info.node_name != PROBE_NODE:
                publishes.setdefault(full_name(info.node_name, info.node_namespace), []).append(topic)
    seen = []
    for who, topics in sorted(publishes.items()):
        ns, _, name = who.rpartition("/")
        try:
            serves = [s for s, _ in node.get_service_names_and_types_by_node(name, ns or "/")]
        except Exception:  # not named yet, or gone (NodeNameNonExistentError)
            serves = []
        seen.append(SeenNode(who, tuple(sorted(set(topics))), tuple(serves)))
    return seen


def full_name(name: str, namespace: str) -> str:
    """``/ns/name`` from a node's name and namespace."""
    return f"{namespace.rstrip('/')}/{name}"


def _followers_caught_up(progress: RecorderProgress) -> bool:
    """Whether every follower topic the recorder has written has as many messages as its leader."""
    written = dict(zip(progress.topics, progress.written, strict=True))
    return all(written[f] >= written[lead] for f, lead in FOLLOWERS if f in written and lead in written)


class RunMonitor:
    """The supervisor's node: progress, shaker heartbeat, graph watch and its diagnostics (see the module doc)."""

    def __init__(self, graph: RunGraph, sim: bool, run_nodes: list[str], recorded: Callable[[str], bool],
                 heartbeat: bool = True) -> None:
        self.graph, self.sim = graph, sim
        self.run_nodes = {f"/{n}" for n in run_nodes} | {f"/{MONITOR_NODE}"}
        self._recorded = recorded
        self._t0 = time.monotonic()
        self._shaker_t0: float | None = None
        """Hardware: when the shaker first reported (monotonic s)."""
        self._first_ns: int | None = None
        self._start_ns: int | None = None
        self._clock_moved = time.monotonic()
        """Simulation: the stamp of simulated t = 0 (``sim/clock_start``); progress counts from it."""
        self._last_ns: int | None = None
        self._suspects: set[tuple[str, str]] = set()
        self._foreign: dict[tuple[str, str], ForeignPublisher] = {}
        self._reported = 0
        self.foreign_nodes: set[str] = set()
        self.stopping = False
        self._loop_s = time.monotonic()
        self._context = _init_context(graph.domain_id)
        self.node = rclpy.create_node(MONITOR_NODE, context=self._context)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._progress: RecorderProgress | None = None
        self._progress_data: tuple = ()
        self._progress_changed = time.monotonic()
        if sim:
            self.node.create_subscription(ClockMsg, "/clock", self._on_clock,  # depth 1: the latest, never a backlog
                                          QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
            self.node.create_subscription(RecorderProgress, "recorder/progress", self._on_progress, 10)
            self.node.create_subscription(ClockMsg, "sim/clock_start", self._on_clock_start, QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        else:
            self._state_sub = self.node.create_subscription(ShakerState, "shaker/state", self._on_shaker_state, 10)
        self._diag = self.node.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.node.create_timer(1.0, self._check_graph, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._stop = threading.Event()
        self._beat: threading.Thread | None = None
        if heartbeat:
            self._hb = self.node.create_publisher(Empty, "shaker/heartbeat", 10)
            self._beat = threading.Thread(target=self._heartbeat_loop, name="shaker-heartbeat", daemon=True)
            self._beat.start()

    # --- progress ----------------------------------------------------------------------------
    def _on_shaker_state(self, _msg: ShakerState) -> None:
        if self._shaker_t0 is None:
            self._shaker_t0 = time.monotonic()
            self.node.destroy_subscription(self._state_sub)

    def _on_clock_start(self, msg: ClockMsg) -> None:
        self._start_ns = stamp_to_ns(msg.clock)

    def _on_clock(self, msg: ClockMsg) -> None:
        ns = stamp_to_ns(msg.clock)
        if ns != self._last_ns:
            self._clock_moved = time.monotonic()
        if self._first_ns is None:
            self._first_ns = ns
        self._last_ns = ns

    def _on_progress(self, msg: RecorderProgress) -> None:
        """Keep the latest progress; note when the recording of the simulated data last grew (the diagnostics,
        logs and parameter events of the nodes go on with the wall clock: they do not count)."""
        data = (msg.clock_written.sec, msg.clock_written.nanosec,
                *((t, n) for t, n in zip(msg.topics, msg.written, strict=True) if t not in WALL_CLOCK_TOPICS))
        if self._progress is None or data != self._progress_data:
            self._progress_changed = time.monotonic()
        self._progress, self._progress_data = msg, data

    def clock_idle_s(self) -> float:
        """Wall seconds since the simulated clock last moved (or since the monitor started)."""
        return time.monotonic() - self._clock_moved

    def wait_recorded(self, timeout_s: float, quiet_s: float = 0.15) -> bool:
        """Simulation, the clock stopped: spin until the recorder has written the last ``/clock`` seen, has nothing
        queued, has a measurement for every frame (:data:`FOLLOWERS`), and has written nothing new for ``quiet_s``
        (the last shaker states of that clock are in); False after ``timeout_s`` (wall s)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.elapsed_s()
            p = self._progress
            if p is None or self._last_ns is None:
                continue
            written_ns = stamp_to_ns(p.clock_written)
            if (written_ns >= self._last_ns and p.queued == 0 and _followers_caught_up(p)
                    and time.monotonic() - self._progress_changed >= quiet_s):
                return True
        return False

    def elapsed_s(self, timeout_s: float = 0.05) -> float | None:
        """Spin once; run time elapsed, s (None until the simulated clock has started, or on hardware the shaker
        reports)."""
        self._loop_s = time.monotonic()
        self._executor.spin_once(timeout_sec=timeout_s)
        self._loop_s = time.monotonic()
        if not self.sim:
            return None if self._shaker_t0 is None else time.monotonic() - self._shaker_t0
        if self._first_ns is None:
            return None
        return (self._last_ns - (self._start_ns if self._start_ns is not None else self._first_ns)) / 1e9

    # --- heartbeat ---------------------------------------------------------------------------
    def _heartbeat_loop(self) -> None:
        while not self._stop.wait(HEARTBEAT_PERIOD_S):
            if self.stopping or time.monotonic() - self._loop_s < LIVENESS_S:
                self._hb.publish(Empty())

    # --- graph watch -------------------------------------------------------------------------
    def _check_graph(self) -> None:
        node = self.node
        names = [full_name(n, ns) for n, ns in node.get_node_names_and_namespaces()]
        suspects: set[tuple[str, str]] = set()
        for name, count in Counter(names).items():
            if name in self.run_nodes and count > 1:
                suspects.add(("*", name))
            elif name not in self.run_nodes:
                self.foreign_nodes.add(name)
        for topic, _types in node.get_topic_names_and_types():
            if topic in INFRASTRUCTURE_TOPICS or not self._recorded(topic):
                continue
            for info in node.get_publishers_info_by_topic(topic):
                who = full_name(info.node_name, info.node_namespace)
                if who not in self.run_nodes:
                    suspects.add((topic, who))
        elapsed = time.monotonic() - self._t0
        for key in suspects & self._suspects:  # seen twice in a row
            self._foreign.setdefault(key, ForeignPublisher(key[0], key[1], round(elapsed, 1)))
        self._suspects = suspects
        self._publish_diagnostics()

    def foreign(self) -> list[ForeignPublisher]:
        """Every foreign publisher flagged so far, in the order seen."""
        return list(self._foreign.values())

    def new_foreign(self) -> list[ForeignPublisher]:
        """Foreign publishers flagged since the last call."""
        flagged = self.foreign()
        new, self._reported = flagged[self._reported:], len(flagged)
        return new

    def _publish_diagnostics(self) -> None:
        foreign = self.foreign()
        if foreign:
            level = DIAG_ERROR
            text = "nodes not part of the run on its graph: " + "; ".join(f.describe() for f in foreign)
        else:
            level, text = DIAG_OK, "only the run's nodes publish on recorded topics"
        values = {"domain_id": self.graph.domain_id, "discovery_range": self.graph.discovery_range,
                  "run_nodes": " ".join(sorted(self.run_nodes)), "foreign_publishers": len(foreign),
                  "foreign_nodes": " ".join(sorted(self.foreign_nodes))}
        values.update({f"foreign {f.describe()}": f.first_seen_s for f in foreign})
        now_ns = self._last_ns if self.sim and self._last_ns is not None else self.node.get_clock().now().nanoseconds
        arr = DiagnosticArray(header=Header(stamp=ns_to_stamp(now_ns)))
        arr.status.append(diagnostic_status(f"{MONITOR_NODE}: graph", f"ros_domain_{self.graph.domain_id}",
                                            level, text, values))
        self._diag.publish(arr)

    def close(self) -> None:
        """Stop the heartbeat, release the node and the context."""
        self._stop.set()
        if self._beat is not None:
            self._beat.join(timeout=1.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self._context.try_shutdown()
