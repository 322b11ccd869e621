"""The run description's ``view:`` section (ROS-free, light: the run's validation imports it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from spinner_common.params import ParamSpec

PORT = ParamSpec("port", 8765, "TCP port of the WebSocket server (0: any free port)", 0, 65535, read_only=True)
HOST = ParamSpec("host", "127.0.0.1", "address the WebSocket server binds (loopback by default; it has no "
                 "authentication)", read_only=True)


@dataclass(frozen=True)
class ViewSpec:
    """``view:`` of a run description: start the Foxglove view bridge (``enabled``) on ``host``:``port``."""

    enabled: bool = False
    host: str = "127.0.0.1"
    port: int = 8765

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError(f"view.enabled must be true or false, got {self.enabled!r}")
        if not isinstance(self.host, str) or not self.host.strip():
            raise ValueError(f"view.host must be a host name or address, got {self.host!r}")
        if isinstance(self.port, bool) or not isinstance(self.port, int) or PORT.check(self.port):
            raise ValueError(f"view.port must be an integer in [{PORT.lo:.0f}, {PORT.hi:.0f}], got {self.port!r}")
        if self.port == 0:
            raise ValueError("view.port must be a fixed port (not 0), so that the URL the run prints is right")

    @classmethod
    def from_dict(cls, data: Any) -> ViewSpec:
        """The section as written (None: the defaults); ValueError naming a bad or unknown key."""
        if data is None:
            return cls()
        if isinstance(data, bool):
            return cls(enabled=data)
        if not isinstance(data, dict):
            raise ValueError(f"view must be a mapping (enabled, host, port) or true/false, got {data!r}")
        unknown = sorted(set(data) - {"enabled", "host", "port"})
        if unknown:
            raise ValueError(f"view: unknown key(s) {', '.join(unknown)} (known: enabled, host, port)")
        return cls(**data)

    @property
    def url(self) -> str:
        """The WebSocket URL a viewer opens (Foxglove: Open connection > Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"
