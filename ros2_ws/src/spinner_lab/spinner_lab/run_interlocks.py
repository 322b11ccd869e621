"""The run's interlocks on ROS: what the supervisor's node hears, the disk, and stopping the drive.

:class:`InterlockWatch` subscribes the supervisor's node (``run_supervisor``) to
``shaker/state`` and ``spinners/state`` and feeds :class:`~spinner_lab.interlocks.Interlocks`;
the run loop adds foreign publishers and the free disk space, and, once one trips, calls
:meth:`InterlockWatch.stop_drive` (``shaker/stop``: the operator's quick stop, then a
shaker/state at zero drive) before it stops the nodes, and writes the trip into the
session (``interlock.yaml``).
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from std_srvs.srv import Trigger

from spinner_interfaces.msg import ShakerState, SpinnerStateArray
from spinner_lab.interlocks import Interlocks, Trip

DISK_CHECK_S = 1.0
"""Wall seconds between two looks at the free disk space."""
STOP_TIMEOUT_S = 5.0
"""How long the run waits for the shaker to confirm the stop (the nodes are stopped anyway); 2 s was too short
for a simulated shaker on a loaded machine."""


class InterlockWatch:
    """The interlocks' ears on the supervisor's node; ``t_s`` is wall seconds since ``t0`` (monotonic)."""

    def __init__(self, node, interlocks: Interlocks, t0: float) -> None:
        self.node, self.interlocks, self.t0 = node, interlocks, t0
        self._disk_at = -DISK_CHECK_S
        self.shaker_states = 0
        self.drive_v: float | None = None
        node.create_subscription(ShakerState, "shaker/state", self._on_shaker, 10)
        node.create_subscription(SpinnerStateArray, "spinners/state", self._on_spinners, 10)
        self._stop = node.create_client(Trigger, "shaker/stop")

    def _t(self) -> float:
        return time.monotonic() - self.t0

    def _on_shaker(self, msg: ShakerState) -> None:
        self.shaker_states += 1
        self.drive_v = msg.drive_amplitude
        self.interlocks.on_shaker_state(msg.state, msg.fault, msg.fault_reason, self._t())

    def _on_spinners(self, msg: SpinnerStateArray) -> None:
        self.interlocks.on_spinner_statuses({s.id: s.status for s in msg.spinners}, self._t())

    def check_disk(self, path: Path) -> None:
        """Free space where the session is written (at most once per DISK_CHECK_S)."""
        t = self._t()
        if t - self._disk_at >= DISK_CHECK_S:
            self._disk_at = t
            self.interlocks.on_disk_free(shutil.disk_usage(path).free, t)

    def stop_drive(self, spin: Callable[[], object]) -> tuple[str, bool]:
        """Call shaker/stop, spinning with ``spin`` until it answers and a newer shaker/state shows zero drive
        (each within STOP_TIMEOUT_S); its answer, and whether the drive was seen at zero."""
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while not self._stop.service_is_ready() and time.monotonic() < deadline:
            spin()
        if not self._stop.service_is_ready():
            return "shaker/stop not available (the node's own fault reaction and heartbeat remain)", False
        future = self._stop.call_async(Trigger.Request())
        while not future.done() and time.monotonic() < deadline:
            spin()
        if not future.done():
            return "shaker/stop did not answer in time", False
        seen, deadline = self.shaker_states, time.monotonic() + STOP_TIMEOUT_S
        while not (self.shaker_states > seen and self.drive_v == 0.0) and time.monotonic() < deadline:
            spin()
        return future.result().message, self.shaker_states > seen and self.drive_v == 0.0


def write_trip(session: Path, trip: Trip, stop_answer: str, drive_at_zero: bool) -> Path:
    """``interlock.yaml`` in the session: which interlock, why, when, what the shaker answered and whether its
    drive was then seen at zero."""
    path = session / "interlock.yaml"
    record = {**trip.to_dict(), "shaker_stop": stop_answer, "drive_seen_at_zero": drive_at_zero}
    path.write_text(yaml.safe_dump({"interlock": record}, sort_keys=False))
    return path
