"""QoS profiles as rosbag2 stores them, and rosbag2's rule for adapting to publishers.

ROS-free: a profile is a plain value here; the nodes translate to and from rclpy.
Durations are nanoseconds; ``None`` means infinite, which rosbag2 writes as
``{sec: 9223372036, nsec: 854775807}``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import yaml
from spinner_common.qos import DATA_QOS_DEPTH

INFINITE_NS = 9223372036854775807
_INFINITE_SEC, _INFINITE_NSEC = divmod(INFINITE_NS, 1_000_000_000)

HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = ("system_default", "automatic", "deprecated", "manual_by_topic", "unknown", "best_available")


def _duration_to_yaml(duration_ns: int | None) -> dict[str, int]:
    if duration_ns is None or duration_ns >= INFINITE_NS:
        return {"sec": _INFINITE_SEC, "nsec": _INFINITE_NSEC}
    sec, nsec = divmod(int(duration_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _duration_from_yaml(node: dict, field: str) -> int | None:
    try:
        sec, nsec = int(node["sec"]), int(node["nsec"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"QoS field {field!r}: expected {{sec, nsec}}, got {node!r}") from exc
    if (sec, nsec) == (_INFINITE_SEC, _INFINITE_NSEC) or sec * 1_000_000_000 + nsec >= INFINITE_NS:
        return None
    return sec * 1_000_000_000 + nsec


def _policy(value: object, allowed: tuple[str, ...], field: str) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(allowed):
        return allowed[value]  # rosbag2 metadata before version 9 stored the rmw enum value
    text = str(value).lower()
    if text not in allowed:
        raise ValueError(f"QoS field {field!r}: {value!r} is not one of {', '.join(allowed)}")
    return text


@dataclass(frozen=True)
class QosProfile:
    """One endpoint's QoS in rosbag2's nine keys (policy names as lower-case words)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int | None = None
    lifespan_ns: int | None = None
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int | None = None
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        _policy(self.history, HISTORY, "history")
        _policy(self.reliability, RELIABILITY, "reliability")
        _policy(self.durability, DURABILITY, "durability")
        _policy(self.liveliness, LIVELINESS, "liveliness")
        if self.depth < 0:
            raise ValueError(f"QoS field 'depth': must be >= 0, got {self.depth}")

    def to_dict(self) -> dict:
        """The nine-key mapping, in rosbag2's key order."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration_to_yaml(self.deadline_ns),
            "lifespan": _duration_to_yaml(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration_to_yaml(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, node: dict) -> QosProfile:
        """Parse one mapping as rosbag2 writes it (names or, before version 9, enum numbers)."""
        if not isinstance(node, dict):
            raise ValueError(f"QoS profile: expected a mapping, got {node!r}")
        try:
            return cls(
                history=_policy(node["history"], HISTORY, "history"),
                depth=int(node["depth"]),
                reliability=_policy(node["reliability"], RELIABILITY, "reliability"),
                durability=_policy(node["durability"], DURABILITY, "durability"),
                deadline_ns=_duration_from_yaml(node["deadline"], "deadline"),
                lifespan_ns=_duration_from_yaml(node["lifespan"], "lifespan"),
                liveliness=_policy(node["liveliness"], LIVELINESS, "liveliness"),
                liveliness_lease_duration_ns=_duration_from_yaml(
                    node["liveliness_lease_duration"], "liveliness_lease_duration"
                ),
                avoid_ros_namespace_conventions=bool(node["avoid_ros_namespace_conventions"]),
            )
        except KeyError as exc:
            raise ValueError(f"QoS profile: missing key {exc.args[0]!r} in {node!r}") from exc


def qos_list_to_yaml(profiles: list[QosProfile]) -> str:
    """The ``offered_qos_profiles`` string of an MCAP channel: a YAML sequence of profiles."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False, default_flow_style=False)


def qos_list_from_yaml(text: str | list | None) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` given as a YAML string or as an already-parsed sequence."""
    node = yaml.safe_load(text) if isinstance(text, str) else text
    if node is None or node == "":
        return []
    if not isinstance(node, list):
        raise ValueError(f"offered_qos_profiles: expected a sequence, got {node!r}")
    return [QosProfile.from_dict(item) for item in node]


def adapt_subscription_qos(offered: list[QosProfile], depth: int) -> QosProfile:
    """The recorder's subscription QoS for a topic, as rosbag2 adapts it.

    Reliable only if every publisher offers reliable; transient_local only if every
    publisher offers transient_local (otherwise best_effort / volatile, which match
    any publisher). Keep-last with ``depth``.
    """
    if depth < 1:
        raise ValueError(f"depth: must be >= 1, got {depth}")
    reliable = bool(offered) and all(p.reliability == "reliable" for p in offered)
    latched = bool(offered) and all(p.durability == "transient_local" for p in offered)
    return QosProfile(
        history="keep_last",
        depth=depth,
        reliability="reliable" if reliable or not offered else "best_effort",
        durability="transient_local" if latched else "volatile",
    )


def adapt_playback_qos(offered: list[QosProfile]) -> QosProfile:
    """The player's publisher QoS for a recorded topic: the recorded policies kept.

    Reliable unless every recorded publisher was best_effort; transient_local when every
    recorded publisher was latched (late subscribers still get it), with the largest depth recorded
    (DATA_QOS_DEPTH when none was).
    """
    if not offered:
        return QosProfile()
    best_effort = all(p.reliability == "best_effort" for p in offered)
    latched = all(p.durability == "transient_local" for p in offered)
    depth = max([p.depth for p in offered if p.depth > 0], default=DATA_QOS_DEPTH)
    return replace(
        QosProfile(),
        depth=depth,
        reliability="best_effort" if best_effort else "reliable",
        durability="transient_local" if latched else "volatile",
    )
