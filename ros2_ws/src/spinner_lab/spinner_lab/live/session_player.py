"""A recorded session served to Foxglove with playback control (ROS-free).

:class:`SessionPlayer` reads a session with :class:`spinner_lab.session.SessionReader`,
offers its topics through :class:`~spinner_lab.live.view_channels.ViewChannels` (the
same channels as the live view, schemas as recorded) and answers the viewer's
playback requests (play, pause, seek, rate) through the SDK's playback capability:
messages go out at their recorded receive times scaled by the rate, the server's time
follows, and the end of the data is announced. A seek restarts the reader and skips
to the requested time (linear in the data before it; the reader tolerates damaged
files). Times are the recording's log times, ns.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import foxglove
from foxglove.websocket import (
    Capability,
    PlaybackCommand,
    PlaybackControlRequest,
    PlaybackState,
    PlaybackStatus,
    ServerListener,
)

from spinner_lab.live.view_channels import ViewChannels, ViewOptions
from spinner_lab.playback import PlaybackClock
from spinner_lab.session import RecordedMessage, SessionReader

MIN_RATE, MAX_RATE = 0.01, 100.0
TIME_PERIOD_NS = 50_000_000  # the server's time goes out at most every 50 ms of recorded time


class SessionPlayer(ServerListener):
    """Serve ``session`` on ``host``:``port`` (0: any free port), paused at its start until a viewer plays."""

    def __init__(self, session: str | Path, host: str = "127.0.0.1", port: int = 8765, rate: float = 1.0,
                 options: ViewOptions | None = None) -> None:
        self.host = host
        self.reader = SessionReader(session)
        topics = self.reader.topics()
        if not topics:
            raise ValueError(f"{session}: the session holds no topics")
        self.start_ns, self.end_ns = self.reader.time_range_ns()
        schemas = self.reader.schemas()
        self.view = ViewChannels(foxglove.Context(), options or ViewOptions())
        self.view.add_topics((name, t.type, schemas.get(t.type) or None) for name, t in sorted(topics.items()))
        self._lock = threading.Lock()
        self.rate = _clamp(rate)
        self.status = PlaybackStatus.Paused
        self.current_ns = self.start_ns
        self._clock: PlaybackClock | None = None
        self._messages: Iterator[RecordedMessage] = iter(())
        self._pending: RecordedMessage | None = None
        self._last_time_ns = 0
        self._seek(self.start_ns)
        self.server = foxglove.start_server(
            name=f"spinner-lab view {Path(session).name}", host=host, port=port, context=self.view.context,
            capabilities=[Capability.PlaybackControl, Capability.Time], server_listener=self,
            playback_time_range=(self.start_ns, self.end_ns))

    @property
    def url(self) -> str:
        """The WebSocket URL a viewer opens."""
        return f"ws://{self.host}:{self.server.port}"

    # ------------------------------------------------------------------ viewer requests (SDK thread)
    def on_playback_control_request(self, request: PlaybackControlRequest) -> PlaybackState:
        with self._lock:
            did_seek = request.seek_time is not None
            if did_seek:
                self._seek(int(request.seek_time))
            self._set_rate(request.playback_speed)
            if request.playback_command == PlaybackCommand.Play:
                self.play()
            elif request.playback_command == PlaybackCommand.Pause:
                self.pause()
            return self._state(did_seek, request.request_id)

    def _state(self, did_seek: bool, request_id: str | None) -> PlaybackState:
        return PlaybackState(status=self.status, current_time=self.current_ns, playback_speed=self.rate,
                             did_seek=did_seek, request_id=request_id)

    def start_playing(self) -> None:
        """Play from the current time (as a viewer's play would)."""
        with self._lock:
            self.play()

    # ------------------------------------------------------------------ control (callers hold the lock)
    def play(self) -> None:
        if self.status in (PlaybackStatus.Paused, PlaybackStatus.Buffering):
            self._clock = PlaybackClock(self.current_ns, self.rate)
            self.status = PlaybackStatus.Playing

    def pause(self) -> None:
        if self.status == PlaybackStatus.Playing:
            self.current_ns = self._clock.playback_time_ns() if self._clock else self.current_ns
            self.current_ns = min(max(self.current_ns, self.start_ns), self.end_ns)
            self._clock = None
            self.status = PlaybackStatus.Paused

    def _set_rate(self, rate: float) -> None:
        rate = _clamp(rate)
        if rate != self.rate:
            playing = self.status == PlaybackStatus.Playing
            self.pause()
            self.rate = rate
            if playing:
                self.play()

    def _seek(self, t_ns: int) -> None:
        t_ns = min(max(t_ns, self.start_ns), self.end_ns)
        self._messages = (m for m in self.reader.messages() if m.log_time_ns >= t_ns)
        self._pending = None
        self.current_ns = t_ns
        if self.status == PlaybackStatus.Ended:
            self.status = PlaybackStatus.Paused
        if self.status == PlaybackStatus.Playing:
            self._clock = PlaybackClock(t_ns, self.rate)

    # ------------------------------------------------------------------ the playing loop (caller's thread)
    def step(self) -> float:
        """Send what is due; the seconds to wait before calling again."""
        with self._lock:
            if self.status != PlaybackStatus.Playing:
                return 0.02
            if self._pending is None:
                self._pending = next(self._messages, None)
                if self._pending is None:
                    self.status, self.current_ns, self._clock = PlaybackStatus.Ended, self.end_ns, None
                    self.server.broadcast_playback_state(self._state(False, None))
                    return 0.02
            m = self._pending
            wait = self._clock.wait_s(m.log_time_ns)
            if wait > 0:
                return min(wait, 0.05)
            self._pending = None
            self.current_ns = m.log_time_ns
            self.view.log(m.topic, m.data, m.log_time_ns)
            if m.log_time_ns - self._last_time_ns >= TIME_PERIOD_NS or m.log_time_ns < self._last_time_ns:
                self._last_time_ns = m.log_time_ns
                self.server.broadcast_time(m.log_time_ns)
            return 0.0

    def serve(self, stop: threading.Event) -> None:
        """Play until ``stop`` is set."""
        while not stop.is_set():
            wait = self.step()
            if wait > 0:
                stop.wait(wait)

    def close(self) -> None:
        self.server.stop()


def _clamp(rate: float) -> float:
    if not rate == rate or rate < MIN_RATE:  # NaN or too slow
        return MIN_RATE
    return min(float(rate), MAX_RATE)
