"""rosbag2's BagMetadata (version 9): one typed structure, serialised in one place.

Times are nanoseconds (``starting_time_ns`` since the Unix epoch, or since the
simulation's epoch when recorded with sim time).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .qos import QosProfile, qos_list_from_yaml

METADATA_FILENAME = "metadata.yaml"
METADATA_VERSION = 9
ROOT_KEY = "rosbag2_bagfile_information"
ROS_DISTRO = "jazzy"


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic: the channel of an MCAP file and a row of metadata.yaml."""

    name: str
    type: str
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ""
    serialization_format: str = "cdr"

    def __post_init__(self) -> None:
        if not self.name.startswith("/"):
            raise ValueError(f"topic name: must be absolute (start with '/'), got {self.name!r}")
        if self.type.count("/") != 2:
            raise ValueError(f"topic {self.name}: type must be 'pkg/msg/Type', got {self.type!r}")

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.type,
            "serialization_format": self.serialization_format,
            "offered_qos_profiles": [p.to_dict() for p in self.offered_qos_profiles],
            "type_description_hash": self.type_description_hash,
        }

    @classmethod
    def from_dict(cls, node: dict) -> TopicInfo:
        try:
            return cls(
                name=str(node["name"]),
                type=str(node["type"]),
                serialization_format=str(node.get("serialization_format", "cdr")),
                offered_qos_profiles=tuple(qos_list_from_yaml(node.get("offered_qos_profiles"))),
                type_description_hash=str(node.get("type_description_hash", "") or ""),
            )
        except KeyError as exc:
            raise ValueError(f"topic_metadata: missing key {exc.args[0]!r}") from exc


@dataclass
class FileInfo:
    """One storage file of a bag (path relative to the bag directory)."""

    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0

    def to_dict(self) -> dict:
        return {
            "path": self.path,
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "duration": {"nanoseconds": int(self.duration_ns)},
            "message_count": int(self.message_count),
        }


@dataclass
class BagMetadata:
    """The whole of metadata.yaml and of the MCAP ``rosbag2`` metadata record."""

    files: list[FileInfo] = field(default_factory=list)
    topics: list[TopicInfo] = field(default_factory=list)
    topic_message_counts: dict[str, int] = field(default_factory=dict)
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def starting_time_ns(self) -> int:
        used = [f for f in self.files if f.message_count]
        return min((f.starting_time_ns for f in used), default=0)

    @property
    def duration_ns(self) -> int:
        used = [f for f in self.files if f.message_count]
        if not used:
            return 0
        return max(f.starting_time_ns + f.duration_ns for f in used) - self.starting_time_ns

    def to_dict(self) -> dict:
        """The mapping under the root key, in rosbag2's key order."""
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [
                {"topic_metadata": t.to_dict(), "message_count": int(self.topic_message_counts.get(t.name, 0))}
                for t in self.topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in self.files],
            "files": [f.to_dict() for f in self.files],
            "custom_data": {str(k): str(v) for k, v in self.custom_data.items()},
            "ros_distro": self.ros_distro,
        }

    def to_record_yaml(self) -> str:
        """``serialized_metadata`` of the MCAP ``rosbag2`` record (no root key)."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)

    def to_file_yaml(self) -> str:
        """The text of metadata.yaml."""
        return yaml.safe_dump({ROOT_KEY: self.to_dict()}, sort_keys=False, default_flow_style=False)

    @classmethod
    def from_dict(cls, node: dict) -> BagMetadata:
        """Parse the mapping (with or without the root key)."""
        if isinstance(node, dict) and ROOT_KEY in node:
            node = node[ROOT_KEY]
        if not isinstance(node, dict):
            raise ValueError(f"bag metadata: expected a mapping, got {type(node).__name__}")
        if node.get("storage_identifier", "mcap") != "mcap":
            raise ValueError(f"bag metadata: storage_identifier {node.get('storage_identifier')!r} is not mcap")
        topics, counts = [], {}
        for row in node.get("topics_with_message_count") or []:
            topic = TopicInfo.from_dict(row["topic_metadata"])
            topics.append(topic)
            counts[topic.name] = int(row.get("message_count", 0))
        files = [
            FileInfo(
                path=str(f["path"]),
                starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                duration_ns=int(f["duration"]["nanoseconds"]),
                message_count=int(f["message_count"]),
            )
            for f in node.get("files") or []
        ]
        if not files:
            files = [FileInfo(path=str(p)) for p in node.get("relative_file_paths") or []]
        return cls(
            files=files,
            topics=topics,
            topic_message_counts=counts,
            custom_data={str(k): str(v) for k, v in (node.get("custom_data") or {}).items()},
            ros_distro=str(node.get("ros_distro", ROS_DISTRO)),
        )


def write_metadata_yaml(bag_dir: Path, metadata: BagMetadata) -> Path:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(bag_dir) / METADATA_FILENAME
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(metadata.to_file_yaml(), encoding="utf-8")
    tmp.replace(path)
    return path


def read_metadata_yaml(bag_dir: Path) -> BagMetadata:
    """Parse ``<bag_dir>/metadata.yaml``; ValueError naming the file when it is not valid."""
    path = Path(bag_dir) / METADATA_FILENAME
    try:
        node = yaml.safe_load(path.read_text(encoding="utf-8"))
        return BagMetadata.from_dict(node)
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: not a valid rosbag2 metadata file ({exc})") from exc
