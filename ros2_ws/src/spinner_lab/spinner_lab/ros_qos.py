"""Translation between rclpy QoS profiles and the session's ROS-free QosProfile."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from spinner_lab.session.qos import INFINITE_NS, QosProfile

_HISTORY = {HistoryPolicy.SYSTEM_DEFAULT: "system_default", HistoryPolicy.KEEP_LAST: "keep_last",
            HistoryPolicy.KEEP_ALL: "keep_all", HistoryPolicy.UNKNOWN: "unknown"}
_RELIABILITY = {ReliabilityPolicy.SYSTEM_DEFAULT: "system_default", ReliabilityPolicy.RELIABLE: "reliable",
                ReliabilityPolicy.BEST_EFFORT: "best_effort", ReliabilityPolicy.UNKNOWN: "unknown",
                ReliabilityPolicy.BEST_AVAILABLE: "best_available"}
_DURABILITY = {DurabilityPolicy.SYSTEM_DEFAULT: "system_default", DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
               DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.UNKNOWN: "unknown",
               DurabilityPolicy.BEST_AVAILABLE: "best_available"}
_LIVELINESS = {LivelinessPolicy.SYSTEM_DEFAULT: "system_default", LivelinessPolicy.AUTOMATIC: "automatic",
               LivelinessPolicy.MANUAL_BY_TOPIC: "manual_by_topic", LivelinessPolicy.UNKNOWN: "unknown",
               LivelinessPolicy.BEST_AVAILABLE: "best_available"}


def _ns(duration: Duration) -> int | None:
    ns = duration.nanoseconds
    return None if ns >= INFINITE_NS or ns == 0 else ns


def from_rclpy(qos: QoSProfile) -> QosProfile:
    """The session profile of an endpoint's rclpy QoS (zero or infinite durations -> infinite)."""
    return QosProfile(
        history=_HISTORY.get(qos.history, "unknown"),
        depth=int(qos.depth),
        reliability=_RELIABILITY.get(qos.reliability, "unknown"),
        durability=_DURABILITY.get(qos.durability, "unknown"),
        deadline_ns=_ns(qos.deadline),
        lifespan_ns=_ns(qos.lifespan),
        liveliness=_LIVELINESS.get(qos.liveliness, "unknown"),
        liveliness_lease_duration_ns=_ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def to_rclpy(profile: QosProfile) -> QoSProfile:
    """An rclpy QoS for a subscription or publisher the recorder or player creates."""
    inverse = {v: k for k, v in _RELIABILITY.items()}
    durability = {v: k for k, v in _DURABILITY.items()}
    history = {v: k for k, v in _HISTORY.items()}
    qos = QoSProfile(
        history=history.get(profile.history, HistoryPolicy.KEEP_LAST),
        depth=max(1, profile.depth),
        reliability=inverse.get(profile.reliability, ReliabilityPolicy.RELIABLE),
        durability=durability.get(profile.durability, DurabilityPolicy.VOLATILE),
    )
    if profile.lifespan_ns:
        qos.lifespan = Duration(nanoseconds=profile.lifespan_ns)
    return qos
