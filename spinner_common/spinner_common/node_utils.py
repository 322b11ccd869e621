"""Shared helpers for the project's thin rclpy nodes: parameters, diagnostics, time.

Every node declares its parameters with a description and, for numbers, a range
(`declare_parameters`: a value of the wrong type, out of range, or for a parameter the node
does not declare stops it at start-up), refuses bad values at run time with a reason and keeps
running (`ParameterGuard`), publishes `diagnostics` at 1 Hz (`diagnostic_status`),
and converts between ROS stamps and integer nanoseconds in one place.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from spinner_common.lifeline import arm_orphan_deadline, die_with_supervisor, supervisor_gone
from spinner_common.params import ParamSpec
from spinner_common.qos import DATA_QOS_DEPTH

__all__ = ["DATA_QOS_DEPTH", "ParamSpec"]  # re-exported: the nodes take them from here

DIAG_OK = DiagnosticStatus.OK
DIAG_WARN = DiagnosticStatus.WARN
DIAG_ERROR = DiagnosticStatus.ERROR
DIAG_STALE = DiagnosticStatus.STALE


def declare_parameters(node: Node, specs: Iterable[ParamSpec], complete: bool = True) -> dict[str, Any]:
    """Declare every spec on ``node``; return the current values by name.

    Raises ValueError naming the parameter if a value given at start-up (command line or
    YAML) has the wrong type or is out of range, so a misconfigured node refuses to start.
    With ``complete`` (these are the last of the node's parameters), a value given for a
    parameter the node never declares is refused too (:func:`refuse_undeclared_parameters`).
    """
    from rclpy.exceptions import ParameterException

    values: dict[str, Any] = {}
    for spec in specs:
        given = _overrides(node).get(spec.name)
        if given is not None:
            try:
                spec.coerce(given.value)
            except ValueError as exc:
                raise ValueError(f"parameter {exc}") from None
            problem = spec.check(given.value)
            if problem:
                raise ValueError(problem)
        try:
            value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except ParameterException as exc:
            raise ValueError(f"parameter {spec.name}: {exc}") from None
        problem = spec.check(value)
        if problem:
            raise ValueError(problem)
        values[spec.name] = value
    if complete:
        refuse_undeclared_parameters(node)
    return values


def _overrides(node: Node) -> dict[str, Parameter]:
    """The parameter values given to ``node`` at start-up (command line, parameter files), by name.

    rclpy keeps them in ``Node._parameter_overrides`` and offers no public accessor (Jazzy).
    """
    return node._parameter_overrides


def given_parameters(node: Node) -> set[str]:
    """Names of the parameters given a value at start-up (as opposed to their defaults)."""
    return set(_overrides(node))


def refuse_undeclared_parameters(node: Node) -> None:
    """ValueError naming every parameter given at start-up that ``node`` has not declared."""
    unknown = sorted(name for name in _overrides(node) if not node.has_parameter(name))
    if unknown:
        known = ", ".join(sorted(node.list_parameters([], 0).names))
        raise ValueError(f"{node.get_name()} has no parameter(s) {', '.join(unknown)} (declared: {known})")


class ParameterGuard:
    """Validate run-time parameter changes; refuse bad ones with a reason, apply good ones.

    ``apply(changes)`` receives {name: value} of an accepted batch and may raise
    ValueError to refuse it (for cross-field checks); the node keeps running either way.
    """

    def __init__(self, node: Node, specs: Iterable[ParamSpec], apply: Callable[[dict[str, Any]], None]) -> None:
        self._specs = {s.name: s for s in specs}
        self._apply = apply
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        changes = {}
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            if spec.read_only:
                return SetParametersResult(successful=False, reason=f"{p.name} is read-only")
            problem = spec.check(p.value)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
            changes[p.name] = p.value
        try:
            if changes:
                self._apply(changes)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)


def diagnostic_status(
    name: str, hardware_id: str, level: int, message: str, values: dict[str, Any]
) -> DiagnosticStatus:
    """A DiagnosticStatus with ``values`` as string key/value pairs."""
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
    )


def ns_to_stamp(t_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def seconds_to_stamp(t_s: float) -> Time:
    """Seconds (float) -> builtin_interfaces/Time, rounded to the nanosecond."""
    return ns_to_stamp(round(t_s * 1e9))


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """(the program's own arguments, ``--ros-args ...`` and everything after it)."""
    if "--ros-args" not in argv:
        return list(argv), []
    i = argv.index("--ros-args")
    return list(argv[:i]), list(argv[i:])


def run_node(factory: Callable[[], Node], logger_name: str, args: list[str] | None = None) -> int:
    """Start rclpy, build the node, spin until SIGINT/SIGTERM, shut down cleanly; return the exit code.

    rclpy's own signal handler is disabled so that a signal never invalidates the
    context in the middle of a callback; both signals raise KeyboardInterrupt in the
    spinning thread instead, between two spin slices: a signal that arrives while
    callbacks run waits for them (at most one slice, 0.1 s, plus the callbacks), so
    that no callback is cut in half (a simulated frame's ground truth published and its
    image not). A ValueError from the factory (bad parameters) is
    logged as a configuration error and gives exit code 2.

    Every publisher the node made is counted (:func:`count_publications`); the counts are logged
    at the end, one line ``published messages: {topic: n, ...}``, so that a test can hold a
    recording against what was actually published.

    Started by a run's supervisor (:mod:`spinner_common.lifeline`), the node also ends
    when the supervisor dies: SIGTERM from the kernel, or its own check of the parent
    pid in every spin slice; an orphan that does not finish its clean shutdown within
    ``lifeline.ORPHAN_EXIT_S`` is ended. Once stopping, further SIGINT/SIGTERM are
    ignored, so that the clean stop (the shaker's taper) always runs to its end.
    """
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    supervisor = die_with_supervisor()

    spinning = False
    pending: list[int] = []

    def _interrupt(signum, _frame) -> None:
        arm_orphan_deadline(supervisor)  # the parent-death signal: the clean stop gets its deadline now
        if spinning:
            pending.append(signum)  # raised once the slice's callbacks are done
            return
        raise KeyboardInterrupt

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = factory()
    except ValueError as exc:
        rclpy.logging.get_logger(logger_name).error(f"bad configuration: {exc}")
        rclpy.try_shutdown()
        return 2
    except KeyboardInterrupt:
        rclpy.try_shutdown()
        return 0
    published = count_publications(node)
    try:
        # spin in short slices: a signal is only handled when Python regains control, and with
        # use_sim_time a stopped clock would otherwise leave the executor waiting forever
        while rclpy.ok():
            spinning = True
            rclpy.spin_once(node, timeout_sec=0.1)
            spinning = False
            if pending:
                raise KeyboardInterrupt
            if supervisor_gone(supervisor):
                rclpy.logging.get_logger(logger_name).error(f"supervisor (pid {supervisor}) is gone: shutting down")
                break
    except KeyboardInterrupt:
        pass
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):  # a second signal must not cut the clean stop short
            signal.signal(sig, signal.SIG_IGN)
        close = getattr(node, "close", None)
        if callable(close):
            close()
        rclpy.logging.get_logger(logger_name).info(f"{PUBLISHED_LOG_PREFIX}{dict(sorted(published.items()))}")
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def end_process(code: int) -> None:
    """End a node's process with ``code`` once :func:`run_node` has shut it down cleanly, without the
    interpreter's finalization: the node is destroyed and its context shut down already, and tearing down
    numpy, scipy, numba and OpenCV took 0.4-0.7 s per process (measured here: the simulator 0.70 s from
    SIGINT to its exit, 0.007 s of it the node's own stop), which every run's stop waited for. Python's and
    C's output buffers are flushed first, so no log line is lost."""
    import ctypes
    import os
    import sys

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    os._exit(code)


PUBLISHED_LOG_PREFIX = "published messages: "
"""The start of :func:`run_node`'s last log line; the rest is a Python dict {topic: messages published}."""


def count_publications(node: Node) -> dict[str, int]:
    """Count the messages each publisher the node has now publishes: {resolved topic: n}, updated in place."""
    counts: dict[str, int] = {}
    for pub in list(node.publishers):
        topic = pub.topic_name
        counts.setdefault(topic, 0)

        def counted(msg, _publish=pub.publish, _topic=topic) -> None:
            _publish(msg)
            counts[_topic] += 1

        pub.publish = counted
    return counts
