"""The plan's one ROS node: what the graph measures, the services a plan drives it through.

Runs rclpy in a background thread. Holds the latest ``shaker/state``, a buffer of the
pair's states from ``spinners/state`` (run time = the message stamps: simulated time in
simulation, the camera's clock on the rig; in simulation the shaker's states, stamped on the
simulated clock, tell the run time too: the plan needs no ``/clock`` stream of its own), calls
``shaker/set_drive``, ``shaker/stop``, ``shaker/reset_fault`` and ``sim/reset``, and publishes the
plan's events on ``plan/events`` (std_msgs/String, one JSON object each) so that the recording marks
every step.
"""

from __future__ import annotations

import itertools
import json
import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from spinner_lab.plans.step_analysis import PairSamples

SIM_NODE = "sim"
"""The simulated rig's node (its parameter service moves the spinners)."""

EVENTS_DEPTH = 1000
"""plan/events kept for late subscribers (a plan's marks: a few per step)."""

PAIR_DEPTH = 1000
"""spinners/state messages queued for the plan (a simulated rig catching up after a stall sends bursts; a
spin-down's decay must not be lost in one)."""

BUFFER_SAMPLES = 200_000
"""Pair states kept (a day at 3 fps)."""


@dataclass(frozen=True)
class ShakerReading:
    """The latest shaker state: controller state name, drive frequency (Hz), target and measured gamma (g), fault."""

    state: str
    frequency_hz: float
    gamma_target_g: float
    gamma_meas_g: float
    fault: str


SHAKER_STATES = {0: "IDLE", 1: "RAMPING", 2: "HOLDING", 3: "STOPPING", 4: "FAULT"}


class RosLink:
    """Owns rclpy (init, node, executor thread) for the plan process."""

    def __init__(self, node_name: str = "plan", sim: bool = True) -> None:
        import rclpy
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        from spinner_interfaces.msg import ShakerState, SpinnerStateArray
        from spinner_interfaces.srv import ResetSim, SetDrive

        self._String, self._Trigger, self._SetDrive, self._ResetSim = String, Trigger, SetDrive, ResetSim
        self._context = rclpy.Context()
        rclpy.init(args=[], context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(node_name, context=self._context)
        self._lock = threading.Lock()
        self._shaker: ShakerReading | None = None
        self.shaker_states = 0
        """shaker/state messages received so far."""
        self._rows: deque[tuple[float, float, float, float, float]] = deque(maxlen=BUFFER_SAMPLES)
        self._lost = False
        self.interruptions = 0
        """Suspensions cleared so far (the suspenders count them; a step restarts its settling after one)."""
        self._statuses: tuple[int, ...] = ()
        self.node.create_subscription(ShakerState, "shaker/state", self._on_shaker, 10)
        self._clock_s: float | None = None
        self._sim = sim
        self.node.create_subscription(SpinnerStateArray, "spinners/state", self._on_pair, PAIR_DEPTH)
        # transient local: a recorder that discovers the topic late still gets every mark
        events_qos = QoSProfile(depth=EVENTS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._events = self.node.create_publisher(String, "plan/events", events_qos)
        self._clients = {
            "set_drive": self.node.create_client(SetDrive, "shaker/set_drive"),
            "stop": self.node.create_client(Trigger, "shaker/stop"),
            "reset_fault": self.node.create_client(Trigger, "shaker/reset_fault"),
            "sim_reset": self.node.create_client(ResetSim, "sim/reset"),
            "sim_parameters": self.node.create_client(SetParameters, f"{SIM_NODE}/set_parameters"),
        }
        self._executor = MultiThreadedExecutor(num_threads=2, context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._executor.spin, name="plan-ros", daemon=True)
        self._thread.start()

    # --- inputs ---------------------------------------------------------------------------
    def _on_shaker(self, msg) -> None:
        reading = ShakerReading(SHAKER_STATES.get(msg.state, "?"), float(msg.frequency_hz), float(msg.gamma_target_g),
                                float(msg.gamma_meas_g), msg.fault)
        with self._lock:
            self._shaker = reading
            self.shaker_states += 1
            if self._sim:  # stamped on the simulated clock
                self._clock_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _on_pair(self, msg) -> None:
        if len(msg.spinners) < 2:
            return
        a, b = msg.spinners[0], msg.spinners[1]
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        lost_code = 3  # SpinnerState.STATUS_LOST
        with self._lock:
            self._statuses = (a.status, b.status)
            self._lost = lost_code in self._statuses
            if not self._lost and (not self._rows or t > self._rows[-1][0]):
                self._rows.append((t, a.theta_rad, b.theta_rad, a.omega_rad_s, b.omega_rad_s))

    def shaker(self) -> ShakerReading | None:
        """The latest shaker state (None before the first)."""
        with self._lock:
            return self._shaker

    def spinner_lost(self) -> bool:
        """Whether a spinner of the latest pair state is LOST."""
        with self._lock:
            return self._lost

    def now_s(self) -> float | None:
        """Run time of the latest pair state, s (None before the first)."""
        with self._lock:
            return self._rows[-1][0] if self._rows else None

    def current_s(self) -> float | None:
        """Run time now: in simulation the latest shaker state's stamp (the simulated clock) when it is ahead of
        the latest pair state (whose processing may lag behind on a loaded machine), else the latest pair state's
        time."""
        with self._lock:
            latest = self._rows[-1][0] if self._rows else None
            return max(latest, self._clock_s) if latest is not None and self._clock_s is not None else latest

    def samples(self, since_s: float = -np.inf) -> PairSamples:
        """The pair's states at run time >= ``since_s``."""
        with self._lock:  # newest first, as far back as asked: O(samples returned), not O(buffer)
            rows = list(itertools.takewhile(lambda r: r[0] >= since_s, reversed(self._rows)))[::-1]
        arr = np.asarray(rows, dtype=float).reshape(-1, 5)
        return PairSamples(arr[:, 0], arr[:, 1:3], arr[:, 3:5])

    # --- outputs --------------------------------------------------------------------------
    def publish_event(self, event: dict[str, Any]) -> None:
        """Publish one plan event (JSON) on ``plan/events``."""
        self._events.publish(self._String(data=json.dumps(event, default=float)))

    def _call(self, name: str, request, timeout_s: float):
        client = self._clients[name]
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f"service {client.srv_name} is not available after {timeout_s:.0f} s")
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout_s):
            raise TimeoutError(f"service {client.srv_name} did not answer within {timeout_s:.0f} s")
        return future.result()

    def set_drive(self, frequency_hz: float, gamma_g: float, ramp_time_s: float, timeout_s: float = 20.0) -> None:
        """Ask the shaker for a new set point (blocking); ValueError with the shaker's reason if refused."""
        resp = self._call("set_drive", self._SetDrive.Request(frequency_hz=float(frequency_hz), gamma_g=float(gamma_g),
                                                              ramp_time_s=float(ramp_time_s)), timeout_s)
        if not resp.accepted:
            raise ValueError(f"the shaker refused {frequency_hz:g} Hz / {gamma_g:.3f} g: {resp.reason}")

    def stop_shaker(self, timeout_s: float = 20.0) -> None:
        """Ramp the shaker down (blocking)."""
        self._call("stop", self._Trigger.Request(), timeout_s)

    def sim_reset(self, theta_rad: list[float], timeout_s: float = 20.0) -> None:
        """Reset the simulated spinners to ``theta_rad`` at their free speeds (blocking); drops older samples."""
        resp = self._call("sim_reset", self._ResetSim.Request(theta_rad=[float(x) for x in theta_rad],
                                                              omega_rad_s=[], restart_time=False), timeout_s)
        if not resp.success:
            raise ValueError(f"sim/reset refused: {resp.message}")

    def set_sim(self, positions_mm: list[tuple[float, float]], free_speeds_rad_s: list[float],
                timeout_s: float = 20.0) -> None:
        """Put the simulated spinners on new centres (mm) with new free speeds (rad/s at gamma_ref; blocking);
        ValueError with the simulator's reason."""
        from rclpy.parameter import Parameter

        values = {"positions_x_mm": [float(p[0]) for p in positions_mm],
                  "positions_y_mm": [float(p[1]) for p in positions_mm],
                  "free_speeds_rad_s": [float(w) for w in free_speeds_rad_s]}
        params = [Parameter(k, Parameter.Type.DOUBLE_ARRAY, v).to_parameter_msg() for k, v in values.items()]
        client = self._clients["sim_parameters"]
        resp = self._call("sim_parameters", client.srv_type.Request(parameters=params), timeout_s)
        refused = [r.reason for r in resp.results if not r.successful]
        if refused:
            raise ValueError(f"the simulated rig refused {values}: {refused[0]}")

    def close(self) -> None:
        """Wait until the plan's marks are delivered, stop the executor, shut this process's rclpy context down."""
        from rclpy.duration import Duration

        self._events.wait_for_all_acked(Duration(seconds=5.0))
        self._executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self._context.try_shutdown()
