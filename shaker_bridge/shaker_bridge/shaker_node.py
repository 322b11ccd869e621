"""shaker_bridge node: the bath acceleration controller on ROS.

Publishes ``shaker/state`` (ShakerState, every control update: 20 Hz with the
default 0.05 s blocks), ``shaker/accel`` (AccelBlock, raw calibrated samples in
0.1 s batches) and ``diagnostics`` (1 Hz); services ``shaker/set_drive``
(SetDrive, validated: refused with the reason), ``shaker/stop`` (the drive
ramps to zero over ``operator_stop_s``, from the next block written) and
``shaker/reset_fault`` (std_srvs/Trigger); subscribes ``shaker/heartbeat``
(std_msgs/Empty): with ``heartbeat_timeout_s`` > 0 the drive is cut when neither a
heartbeat nor a command arrives in time (loss of the ROS side). A supervised run sets
``autostart_on_heartbeat``: the drive ramps up at the first heartbeat, not before.
With the sim backend on simulated time a heartbeat counts at the node clock's time
when it is handled, so a node that falls behind and catches up in one go does not
see a gap that its supervisor never left.

The backend is any registered in the entry-point group ``spinner_lab.shaker_backends``
(parameter ``backend``); its own parameters (``ShakerBackend.PARAMS``) are declared
beside the node's (:mod:`shaker_bridge.node_params`).

Timing: a simulated plant (``paced_by_node_clock``, e.g. ``sim``) is stepped by a timer
on the node clock, so with ``use_sim_time`` it runs on the simulated clock, as fast as
that goes. A hardware backend is stepped by its own thread, paced by the DAQ's sample clock; if the
process dies, the DAQ halts on underflow (no regeneration) and the output idles at
zero volts. On hardware the loop thread owns the controller: it holds it while the DAQ delivers a block,
so the services' commands wait in an inbox that the loop takes between two blocks (a lock taken from
the executor would lose to the loop, which takes it again at once: a heartbeat starved that way for a
second on a loaded machine and faulted a healthy run). A heartbeat takes nothing (one time stamp). All
control logic is in :mod:`shaker_bridge.controller`.
"""

from __future__ import annotations

import math
import os
import queue
import threading
import traceback
from array import array
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from spinner_common.node_utils import (
    DATA_QOS_DEPTH,
    DIAG_ERROR,
    DIAG_OK,
    DIAG_WARN,
    declare_parameters,
    diagnostic_status,
    end_process,
    run_node,
)
from std_msgs.msg import Empty, Header
from std_srvs.srv import Trigger

from spinner_interfaces.msg import AccelBlock
from spinner_interfaces.msg import ShakerState as ShakerStateMsg
from spinner_interfaces.srv import SetDrive

from .backends import backend_class
from .backends.base import BackendError
from .commissioning_file import commissioning_problems, load_commissioning
from .config import build_config
from .controller import ShakerController, StatusRecord
from .faults import FaultCode
from .injection import parse_injection
from .node_params import BACKEND, node_param_specs
from .safety import DEFAULT_TABLE
from .states import ShakerState

EXIT_LOOP_FAILED = 3
"""Exit code of a shaker node whose drive loop failed (the drive was cut first)."""

CATCH_UP_BLOCKS = 20
"""Sim backend: blocks one timer callback steps at most when the node is behind its clock; the next tick goes on,
and the services and heartbeats waiting between two ticks are answered meanwhile (200 blocks in one callback
kept ``shaker/stop`` from answering within 2 s on a loaded machine)."""

COMMAND_TIMEOUT_S = 2.0
"""Hardware: wall seconds a service waits for the drive loop to take its command (normally within one block)."""

OUTBOX_UPDATES = 200
"""Hardware: updates waiting to be published at most (10 s of 0.05 s blocks); beyond, they are counted, dropped."""

STATE_CODES = {
    ShakerState.IDLE: ShakerStateMsg.STATE_IDLE,
    ShakerState.RAMPING: ShakerStateMsg.STATE_RAMPING,
    ShakerState.HOLDING: ShakerStateMsg.STATE_HOLDING,
    ShakerState.STOPPING: ShakerStateMsg.STATE_STOPPING,
    ShakerState.FAULT: ShakerStateMsg.STATE_FAULT,
}

def state_message(rec: StatusRecord, header: Header, ceiling_g: float, backend: str) -> ShakerStateMsg:
    """ShakerState from one controller update."""
    msg = ShakerStateMsg(header=header, state=STATE_CODES[rec.state], frequency_hz=rec.frequency_hz,
                         gamma_set_g=rec.gamma_set_g, gamma_target_g=rec.gamma_target_g,
                         gamma_meas_g=rec.gamma_meas_g, gamma_ceiling_g=ceiling_g, rocking=rec.rocking,
                         drive_amplitude=rec.drive_v, drive_unit="V", measurement_valid=bool(rec.estimate_valid),
                         fault="" if rec.fault == FaultCode.NONE else rec.fault.value.lower(),
                         fault_reason=rec.fault_reason, warnings=[w.value.lower() for w in rec.warnings],
                         backend=backend)
    msg.sensor_gamma_g = [c.gamma_g for c in rec.channels]
    msg.sensor_phase_rad = [c.phase_rad for c in rec.channels]
    msg.sensor_thd = [c.thd for c in rec.channels]
    ratios = [c.subharmonic_ratio for c in rec.channels if math.isfinite(c.subharmonic_ratio)]
    msg.faraday_subharmonic_g = float(np.mean(ratios) * rec.gamma_meas_g) if ratios else math.nan
    return msg


class ShakerNode(Node):
    """Thin ROS wrapper around ShakerController and a backend."""

    def __init__(self) -> None:
        super().__init__("shaker_bridge")
        backend = declare_parameters(self, [BACKEND], complete=False)["backend"]
        specs = node_param_specs(backend)
        v = self.v = {"backend": backend, **declare_parameters(self, specs[1:])}
        injections = [parse_injection(text) for text in filter(None, v["inject"])]
        cls = backend_class(backend)
        own = {spec.name: v[spec.name] for spec in cls.PARAMS}
        self.backend = cls(block_s=v["block_s"], sample_rate_hz=v["sample_rate_hz"],
                           latency_blocks=v["latency_blocks"], **own)
        calib = tuple(v["calibration_v_per_g"])
        drive_map = v["drive_map_file"] or self._commissioned_map(v["commissioning_file"], calib)
        self.controller = ShakerController(self.backend, build_config(
            self.backend, calibration_v_per_g=None if calib == (0.0, 0.0) else calib,
            drive_map_path=drive_map, faraday_table_path=v["faraday_table_file"] or DEFAULT_TABLE,
            ceiling_g=v["ceiling_g"], margin=v["margin"], ramp_g_s=v["ramp_g_s"],
            heartbeat_timeout_s=v["heartbeat_timeout_s"] or None))
        for name, at_s, params in injections:
            self.backend.inject(name, at_s, **params)
        self.pub_state = self.create_publisher(ShakerStateMsg, "shaker/state", DATA_QOS_DEPTH)
        self.pub_accel = self.create_publisher(AccelBlock, "shaker/accel", DATA_QOS_DEPTH)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_service(SetDrive, "shaker/set_drive", self.on_set_drive)
        self.create_service(Trigger, "shaker/stop", self.on_stop)
        self.create_service(Trigger, "shaker/reset_fault", self.on_reset_fault)
        self.create_subscription(Empty, "shaker/heartbeat", self.on_heartbeat, 10)
        self._awaiting_heartbeat = bool(v["autostart_on_heartbeat"] and not v["autostart"] and v["gamma_g"] > 0)
        if self._awaiting_heartbeat:  # a set point that would be refused at the first heartbeat is refused now
            ok, reason = self.controller.config.ceiling.check_setpoint(v["frequency_hz"], v["gamma_g"])
            if not (ok and self.controller.config.drive_map.covers(v["frequency_hz"])):
                raise ValueError(f"start-up set point refused: {reason if not ok else 'outside the drive map'}")
        self._lock = threading.Lock()
        self._inbox: queue.SimpleQueue[tuple[Callable[[], object], Future]] = queue.SimpleQueue()
        self._accel: list[np.ndarray] = []
        self._drive: list[np.ndarray] = []
        self._accel_start: tuple[int, Header] | None = None
        self.last: StatusRecord | None = None
        self.updates = 0
        if v["autostart"] and v["gamma_g"] > 0:
            ok, reason = self.controller.set_drive(v["frequency_hz"], v["gamma_g"], v["ramp_g_s"])
            if not ok:
                raise ValueError(f"start-up set point refused: {reason}")
        self._stop = threading.Event()
        self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(f"backend {v['backend']}, ceiling at {v['frequency_hz']} Hz: "
                               f"{self._ceiling_g(v['frequency_hz']):.3f} g")
        if not self.backend.paced_by_node_clock:
            self._raise_priority(v["nice"], v["realtime_priority"])
            self._outbox: queue.Queue = queue.Queue(maxsize=OUTBOX_UPDATES)
            self.unpublished = 0
        self._clock_start_ns: int | None = None
        self.controller.start()  # last: on hardware the DAQ's clock runs from here and the loop must keep up
        if self.backend.paced_by_node_clock:
            self.create_timer(v["block_s"], self._sim_tick)
        else:
            for loop in (self._hardware_loop, self._publish_loop):
                threading.Thread(target=loop, daemon=True).start()

    def _commissioned_map(self, path: str, calib: tuple[float, float]) -> str | None:
        """The drive map of commissioning file ``path`` (None without one), which must fit this DAQ and these
        sensitivities (ValueError: bad configuration)."""
        if not path:
            return None
        try:
            c = load_commissioning(path)
            problems = commissioning_problems(c, self.backend.device_info(), None if calib == (0.0, 0.0) else calib)
        except (ValueError, BackendError) as exc:
            self.backend.close()
            raise ValueError(f"commissioning_file: {exc}") from None
        if problems:
            self.backend.close()
            raise ValueError(f"commissioning_file {path} does not fit this rig: {'; '.join(problems)}")
        return str(c.drive_map_path)

    def _raise_priority(self, nice: int, realtime_priority: int) -> None:
        """Scheduling: the nice value of every thread of the node (the DDS threads too: a starved DDS thread can
        block a reliable publish, whose thread may hold the GIL the DAQ loop needs) and of the Linux scheduling
        autogroup when the node leads its own session (as a run starts it: nice does not count across sessions
        otherwise), and optionally SCHED_RR for this thread and the threads it starts (the DAQ loop, the
        publisher). A refusal is logged, not fatal."""
        try:
            if nice:  # on Linux a nice value is per thread: also the DDS threads started before this one
                for tid in os.listdir("/proc/self/task") if Path("/proc/self/task").is_dir() else ["0"]:
                    os.setpriority(os.PRIO_PROCESS, int(tid), nice)
                autogroup = Path("/proc/self/autogroup")
                if os.getsid(0) == os.getpid() and autogroup.exists():
                    autogroup.write_text(str(nice))
            if realtime_priority:
                os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(realtime_priority))
        except OSError as exc:
            self.get_logger().warn(f"could not raise the scheduling priority ({exc.strerror}): the DAQ loop may be "
                                   "starved and underflow on a busy machine")

    # --- commands --------------------------------------------------------------------------
    def _command(self, fn: Callable[[], object]) -> object:
        """Run ``fn`` on the controller between two control updates and return its result: the drive loop takes
        it from the inbox on hardware (RuntimeError if it does not within :data:`COMMAND_TIMEOUT_S`), under the
        lock otherwise."""
        if self.backend.paced_by_node_clock:
            with self._lock:
                return fn()
        future: Future = Future()
        self._inbox.put((fn, future))
        try:
            return future.result(timeout=COMMAND_TIMEOUT_S)
        except TimeoutError:
            future.cancel()
            raise RuntimeError(f"the drive loop did not take the command within {COMMAND_TIMEOUT_S:g} s") from None

    def _take_commands(self) -> None:
        """Drive loop, lock held: run the commands waiting in the inbox."""
        while True:
            try:
                fn, future = self._inbox.get_nowait()
            except queue.Empty:
                return
            if future.set_running_or_notify_cancel():
                try:
                    future.set_result(fn())
                except Exception as exc:  # the caller gets it
                    future.set_exception(exc)

    def on_heartbeat(self, _msg: Empty) -> None:
        """A supervisor's heartbeat: keeps the drive alive; the first one starts it if asked to."""
        if self._awaiting_heartbeat:
            self._awaiting_heartbeat = False
            try:
                ok, reason = self._command(lambda: self.controller.set_drive(
                    self.v["frequency_hz"], self.v["gamma_g"], self.v["ramp_g_s"]))
            except RuntimeError as exc:  # the drive stays at rest
                ok, reason = False, f"not applied: {exc}"
            (self.get_logger().info if ok else self.get_logger().error)(f"first heartbeat: set point {reason}")
        t_s = None
        if self._clock_start_ns is not None:  # sim backend: the sample clock follows the node clock
            t_s = max(self.controller.t_s, (self.get_clock().now().nanoseconds - self._clock_start_ns) / 1e9)
        self.controller.heartbeat(t_s)  # one time stamp: taken without waiting for the drive loop

    def on_set_drive(self, req: SetDrive.Request, resp: SetDrive.Response) -> SetDrive.Response:
        def set_drive() -> tuple[bool, str]:
            ramp = None  # the configured rate, unless a ramp time is asked for
            if req.ramp_time_s > 0 and math.isfinite(req.ramp_time_s) and math.isfinite(req.gamma_g):
                now_g = self.last.gamma_set_g if self.last is not None and math.isfinite(self.last.gamma_set_g) else 0.0
                ramp = abs(req.gamma_g - now_g) / req.ramp_time_s or None
            answer = self.controller.set_drive(req.frequency_hz, req.gamma_g, ramp)
            self.controller.heartbeat()
            return answer

        try:
            ok, reason = self._command(set_drive)
        except RuntimeError as exc:
            ok, reason = False, str(exc)
        resp.gamma_ceiling_g = self._ceiling_g(req.frequency_hz)
        resp.accepted, resp.reason = bool(ok), reason
        if ok:  # one severity per call site: rclpy refuses a call site that changes it
            self.get_logger().info(f"set_drive: {reason}")
        else:
            self.get_logger().warning(f"set_drive: {reason}")
        return resp

    def _ceiling_g(self, f_hz: float) -> float:
        """The safety ceiling at ``f_hz`` (g); NaN for a frequency that is not a positive number."""
        if not (math.isfinite(f_hz) and f_hz > 0):
            return math.nan
        return float(self.controller.config.ceiling.gamma_max_g(f_hz))

    def on_stop(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        """Without the lock (the DAQ loop holds it while it waits for a block): the next block tapers."""
        within_s = self.controller.config.operator_stop_s
        self.controller.request_stop(within_s)
        state = self.controller.state
        resp.success = True
        resp.message = (f"stopping: the drive ramps to zero over {within_s:g} s from the next block"
                        if state in (ShakerState.RAMPING, ShakerState.HOLDING) else f"nothing to stop ({state.value})")
        self.get_logger().info(f"shaker/stop: {resp.message}")
        return resp

    def on_reset_fault(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        try:
            resp.success, resp.message = self._command(self.controller.reset_fault)
        except RuntimeError as exc:
            resp.success, resp.message = False, str(exc)
        return resp

    # --- the control loop ------------------------------------------------------------------
    def step(self) -> None:
        """One control update: process a block, publish state and (batched) raw samples."""
        with self._lock:
            rec = self.controller.step()
            blk = self.controller.last_block
        self._publish(rec, blk)

    def _publish(self, rec: StatusRecord, blk) -> None:
        """Publish one update's state and batch its raw samples."""
        g = self.controller.config.calibration.to_g(blk.samples_v) if blk is not None else None
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.v["frame_id"])
        self.pub_state.publish(state_message(rec, header, self._ceiling_g(rec.frequency_hz), self.v["backend"]))
        if rec.state is ShakerState.FAULT and (self.last is None or self.last.state is not ShakerState.FAULT):
            self.get_logger().error(f"FAULT {rec.fault.value} at t={rec.t_s:.3f} s: {rec.fault_reason}")
        self.last, self.updates = rec, self.updates + 1
        if g is not None:
            self._batch_accel(blk.start_sample, g, blk, header, rec.frequency_hz)

    def _sim_tick(self) -> None:
        """Step the simulated plant as many blocks as the node clock has advanced (catches up skipped ticks)."""
        now_ns = self.get_clock().now().nanoseconds
        if now_ns == 0:
            return  # use_sim_time and no clock yet
        if self._clock_start_ns is None:
            self._clock_start_ns = now_ns
        due = int((now_ns - self._clock_start_ns) / 1e9 / self.v["block_s"]) + 1
        for _ in range(min(max(0, due - self.updates), CATCH_UP_BLOCKS)):
            self.step()

    def _batch_accel(self, start: int, g: np.ndarray, blk, header: Header, f_hz: float) -> None:
        if self._accel_start is None:
            self._accel_start = (start, header)
        self._accel.append(g)
        if blk.truth is not None and "drive_v" in blk.truth:
            self._drive.append(np.asarray(blk.truth["drive_v"]))
        n = sum(a.shape[1] for a in self._accel)
        if n < self.v["accel_batch_s"] * self.backend.sample_rate_hz - 0.5:
            return
        first, first_header = self._accel_start
        samples = np.concatenate(self._accel, axis=1)
        msg = AccelBlock(header=first_header, sample_rate_hz=float(self.backend.sample_rate_hz),
                         first_sample_index=int(first), channel_count=samples.shape[0],
                         channel_names=[f"accel_{i}" for i in range(samples.shape[0])], frequency_hz=float(f_hz),
                         clipped=bool(self.last is not None and self.last.fault == FaultCode.ADC_CLIP))
        msg.samples_g = array("f", samples.T.astype(np.float32).tobytes())
        if len(self._drive) == len(self._accel):
            msg.drive = array("f", np.concatenate(self._drive).astype(np.float32).tobytes())
        self.pub_accel.publish(msg)
        self._accel, self._drive, self._accel_start = [], [], None

    def _hardware_loop(self) -> None:
        """Step the DAQ as fast as its sample clock delivers blocks; another thread publishes, so that a slow
        DDS write never delays the next drive block (an underflow would halt the output).

        Any error in the loop is a fault of the node itself: the drive is cut (taper, then the DAQ
        released, which idles its output at 0 V) and the process ends with :data:`EXIT_LOOP_FAILED`, so
        that its run stops and names it, rather than a node that lives on without a drive loop."""
        try:
            while not self._stop.is_set():
                with self._lock:
                    self._take_commands()
                    rec = self.controller.step()
                    blk = self.controller.last_block
                try:
                    self._outbox.put_nowait((rec, blk))
                except queue.Full:
                    self.unpublished += 1
        except Exception:  # whatever it is, the drive must not be left running
            self.get_logger().fatal(f"the drive loop failed; cutting the drive:\n{traceback.format_exc()}")
            self._stop.set()
            with self._lock:
                try:
                    self.controller.abort("drive loop failed")
                    for _ in range(2 + self.backend.latency_blocks):
                        self.controller.step()
                except Exception:  # the taper failed too: releasing the DAQ zeroes it
                    pass
                finally:
                    self.backend.close()
            os._exit(EXIT_LOOP_FAILED)

    def _publish_loop(self) -> None:
        while not self._stop.is_set():
            try:
                rec, blk = self._outbox.get(timeout=0.1)
            except queue.Empty:
                continue
            self._publish(rec, blk)

    def publish_diagnostics(self) -> None:
        rec = self.last
        if rec is None:
            return
        if rec.state == ShakerState.FAULT:
            level, text = DIAG_ERROR, f"FAULT {rec.fault.value}: {rec.fault_reason}"
        elif rec.warnings:
            level, text = DIAG_WARN, ", ".join(w.value for w in rec.warnings)
        else:
            level, text = DIAG_OK, rec.state.value
        values = {"state": rec.state.value, "frequency_hz": rec.frequency_hz, "gamma_set_g": rec.gamma_set_g,
                  "gamma_meas_g": rec.gamma_meas_g, "drive_v": rec.drive_v, "rocking": rec.rocking,
                  "updates": self.updates, "backend": self.v["backend"],
                  "unpublished_updates": getattr(self, "unpublished", 0)}
        arr = DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()))
        arr.status.append(diagnostic_status(f"{self.get_name()}: shaker", self.v["backend"], level, text, values))
        self.pub_diag.publish(arr)

    def close(self) -> None:
        """Taper the drive to zero and release the DAQ (also on Ctrl-C / SIGTERM)."""
        self._stop.set()
        with self._lock:
            try:
                self.controller.abort("node shutting down")
                for _ in range(2 + self.backend.latency_blocks):
                    self.controller.step()
            finally:
                self.backend.close()


def main(args: list[str] | None = None) -> None:
    """Console script ``shaker_node`` (``ros2 run shaker_bridge shaker_node``)."""
    end_process(run_node(ShakerNode, "shaker_bridge", args))


if __name__ == "__main__":
    main()
