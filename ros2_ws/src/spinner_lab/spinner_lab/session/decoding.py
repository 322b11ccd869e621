"""Decoding recorded CDR messages with the message definitions stored in the session.

The types come from each file's ``ros2msg`` schemas (the root definition plus its
dependencies, as rosbag2 writes them) and are decoded by ``rosbags``' type system,
so a session reads back without the generated ROS messages and without hand-written
CDR parsing. Decoded messages are rosbags dataclasses with the fields of the .msg
(nested messages as attributes, numeric arrays as numpy arrays).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class DecodedMessage:
    """One recorded message decoded: topic, type (``pkg/msg/Type``), message, receive and source time (ns)."""

    topic: str
    type: str
    message: Any
    log_time_ns: int
    publish_time_ns: int


class MessageDecoder:
    """Decodes the types whose schema text it holds; one rosbags typestore per type, built on first use."""

    def __init__(self, schemas: dict[str, str]) -> None:
        self._schemas = dict(schemas)
        self._stores: dict[str, Any] = {}

    def check(self, type_name: str) -> None:
        """Build the type's decoder now; ValueError when its definition is missing or does not parse."""
        if type_name in self._stores:
            return
        text = self._schemas.get(type_name, "")
        if not text.strip():
            raise ValueError(f"the session holds no message definition for {type_name}")
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # only readers that decode pay for it

        store = get_typestore(Stores.EMPTY)
        try:
            store.register(get_types_from_msg(text, type_name))
        except Exception as exc:  # rosbags raises its own parse and type errors
            raise ValueError(f"the stored definition of {type_name} does not parse: {exc}") from None
        self._stores[type_name] = store

    def decode(self, type_name: str, data: bytes) -> Any:
        """The message of CDR ``data``; ValueError when the bytes are not a ``type_name``."""
        self.check(type_name)
        try:
            return self._stores[type_name].deserialize_cdr(data, type_name)
        except Exception as exc:  # struct, index, unicode and rosbags errors on malformed CDR
            raise ValueError(f"not a valid {type_name} message: {exc}") from None
