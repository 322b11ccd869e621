"""Back-pressure of the simulated camera: no more than N frames ahead of their measurement (ROS-free).

A simulated run renders frames faster than real time; the tracker measures them in
another process. On a loaded machine the tracker falls behind and, with a bounded
transport history, frames would be lost. With pacing on, the simulator holds its clock
while ``max_ahead`` published frames still wait for their measurement (a
``spinners/state`` with the frame's stamp or a later one), so a run loses no frame
whatever the load: the real-time factor becomes a ceiling. A measurement that does not
come within ``timeout_s`` wall seconds (the tracker died or was never there) releases the
clock, so the simulation never hangs on a missing consumer.
"""

from __future__ import annotations

from collections import deque


class FramePacer:
    """Frames in flight between the simulator and whoever measures them.

    ``max_ahead``: frames published but not measured that hold the clock (0: pacing off).
    ``timeout_s``: wall seconds a held clock waits before it goes on anyway.
    Times are wall seconds of a monotonic clock; stamps are integers (ns).
    """

    def __init__(self, max_ahead: int, timeout_s: float) -> None:
        self.max_ahead, self.timeout_s = int(max_ahead), float(timeout_s)
        self._in_flight: deque[int] = deque()
        self._held_since: float | None = None
        self.holds = 0
        """Times the clock was held."""
        self.timeouts = 0
        """Times a held clock went on without the measurement."""

    def published(self, stamp_ns: int) -> None:
        """A frame with this stamp went out."""
        if self.max_ahead > 0:
            self._in_flight.append(stamp_ns)

    def measured(self, stamp_ns: int) -> None:
        """A measurement of the frame with this stamp arrived (every earlier frame counts as done too)."""
        while self._in_flight and self._in_flight[0] <= stamp_ns:
            self._in_flight.popleft()

    @property
    def in_flight(self) -> int:
        """Frames published and not measured yet."""
        return len(self._in_flight)

    def may_publish(self, now_s: float) -> bool:
        """Whether the next frame may go out now (False: hold the clock)."""
        if self.max_ahead <= 0 or len(self._in_flight) < self.max_ahead:
            self._held_since = None
            return True
        if self._held_since is None:
            self._held_since = now_s
            self.holds += 1
        if now_s - self._held_since < self.timeout_s:
            return False
        self.timeouts += 1  # nobody measures: forget what is in flight and go on
        self._in_flight.clear()
        self._held_since = None
        return True
