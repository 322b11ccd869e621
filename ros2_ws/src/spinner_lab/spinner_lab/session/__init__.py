"""Session storage: rosbag2-compatible (Jazzy) MCAP bag directories, ROS-free.

One seam, as rosbag2 has: the recorder, the player and the verbs use these classes;
the MCAP layout lives in :mod:`.mcap_io` only.
"""

from .info import RUN_RECORD, SessionInfo, format_info, session_info
from .lock import SessionLockedError
from .metadata import BagMetadata, FileInfo, TopicInfo, read_metadata_yaml, write_metadata_yaml
from .paths import BagPath, resolve_bag
from .qos import QosProfile, adapt_playback_qos, adapt_subscription_qos
from .queued_writer import QueuedWriter, WriterStats
from .reader import RecordedMessage, SessionReader
from .recover import RecoverResult, recover
from .schema import message_definition, type_hash
from .writer import SessionWriter, storage_file_name

__all__ = [
    "RUN_RECORD",
    "BagMetadata",
    "BagPath",
    "FileInfo",
    "QosProfile",
    "QueuedWriter",
    "RecordedMessage",
    "RecoverResult",
    "SessionInfo",
    "SessionLockedError",
    "SessionReader",
    "SessionWriter",
    "TopicInfo",
    "WriterStats",
    "adapt_playback_qos",
    "adapt_subscription_qos",
    "format_info",
    "message_definition",
    "read_metadata_yaml",
    "recover",
    "resolve_bag",
    "session_info",
    "storage_file_name",
    "type_hash",
    "write_metadata_yaml",
]
