"""spinner_sim node: the simulated rig, publishing exactly what the hardware publishes.

Topics (relative names, moved by a namespace): publishes ``camera/image_raw``
(sensor_msgs/Image mono8), ``camera/image_raw/compressed`` (PNG, optional),
``camera/camera_info`` (camera mode), ``spinners/state`` (model mode),
``sim/ground_truth``, ``diagnostics``, ``sim/clock_start`` (latched: the stamp of simulated
t = 0) and, when faster than real time, ``/clock``
(absolute, where rclpy's time source listens, so a namespace does not move it);
subscribes ``shaker/state``; service ``sim/reset``. All model and rendering logic is in :mod:`spinner_sim.rig` and
:mod:`spinner_sim.render`; this module only translates to and from ROS.

Time: simulated time starts at the wall-clock time the node started (so recordings
carry real dates) and advances ``real_time_factor`` times as fast as the wall
clock, or slower: with ``max_frames_ahead`` the clock is held while that many frames
wait for their measurement on ``spinners/state`` (:mod:`spinner_sim.pacing`), and with
``recorder_window_s`` while it is that far ahead of the last ``/clock`` the recorder has
written (``recorder/progress``): in simulation time is ours, so nothing is lost to a slow
tracker or recorder. ``hold_at_s`` stops the clock at a run's end. A rendered
frame, its camera_info and its ground truth share one stamp: the exposure time.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from spinner_common.image_msgs import mono8_to_image, mono8_to_png
from spinner_common.node_utils import (
    DATA_QOS_DEPTH,
    DIAG_OK,
    DIAG_WARN,
    ParameterGuard,
    declare_parameters,
    diagnostic_status,
    end_process,
    given_parameters,
    ns_to_stamp,
    run_node,
    stamp_to_ns,
)
from std_msgs.msg import Header

from spinner_interfaces.msg import RecorderProgress, ShakerState, SpinnerState, SpinnerStateArray
from spinner_interfaces.srv import ResetSim

from .node_params import LIVE_PARAMS, PARAMS, camera_realism, rig_params
from .pacing import FramePacer
from .realism import BathState
from .render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose
from .rig import DriveAssumption, SimRig, measured_drive


class SimNode(Node):
    """Thin ROS wrapper around SimRig + FrameRenderer."""

    def __init__(self) -> None:
        super().__init__("spinner_sim")
        self.v = declare_parameters(self, PARAMS)
        self.rig = SimRig(rig_params(self.v), DriveAssumption(self.v["gamma_ref_g"], self.v["free_speed_exponent"]),
                          self.v["method_torques"])
        self.camera_mode = self.v["output_mode"] == "camera"
        if self.camera_mode:
            self.camera = CameraModel(width_px=self.v["width_px"], height_px=self.v["height_px"],
                                      px_per_mm=self.v["px_per_mm"])
            style = SceneStyle(noise_dn=self.v["noise_dn"], blur_px=self.v["blur_px"], jitter_mm=self.v["jitter_mm"],
                               illumination_gradient=self.v["illumination_gradient"], seed=self.v["seed"])
            self.realism = camera_realism(self.v, given_parameters(self))
            self.renderer = FrameRenderer(self.camera, style, self.realism, self.rig.params)
            if self.v["publish_raw"]:
                self.pub_image = self.create_publisher(Image, "camera/image_raw", DATA_QOS_DEPTH)
            if self.v["publish_compressed"]:
                self.pub_png = self.create_publisher(CompressedImage, "camera/image_raw/compressed", DATA_QOS_DEPTH)
            self.pub_info = self.create_publisher(CameraInfo, "camera/camera_info", DATA_QOS_DEPTH)
        else:
            self.pub_state = self.create_publisher(SpinnerStateArray, "spinners/state", DATA_QOS_DEPTH)
        self.pub_truth = self.create_publisher(SpinnerStateArray, "sim/ground_truth", DATA_QOS_DEPTH)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.pub_clock = None
        if self.v["publish_clock"]:
            self.pub_clock = self.create_publisher(ClockMsg, "/clock", QoSProfile(
                depth=DATA_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        self.pub_clock_start = self.create_publisher(ClockMsg, "sim/clock_start", QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_subscription(ShakerState, "shaker/state", self.on_shaker, 10)
        self.pacer = FramePacer(self.v["max_frames_ahead"] if self.camera_mode else 0, self.v["pace_timeout_s"])
        if self.pacer.max_ahead:
            self.create_subscription(SpinnerStateArray, "spinners/state",
                                     lambda m: self.pacer.measured(stamp_to_ns(m.header.stamp)), DATA_QOS_DEPTH)
        self.recorded_s = 0.0
        """Simulated time of the last /clock the recorder has written (its back-pressure)."""
        self.recorder_seen_wall = time.monotonic()
        self.recorder_holds = self.recorder_timeouts = 0
        self.follower_lag = 0
        """How many messages the slowest follower topic lags its leader in the recording (recorder_followers)."""
        self.follow_followers = True
        if self.v["recorder_window_s"] > 0:
            self.create_subscription(RecorderProgress, "recorder/progress", self.on_recorder_progress, 10)
        self.create_service(ResetSim, "sim/reset", self.on_reset)
        self.t0_ns = (time.time_ns() // 1_000_000_000) * 1_000_000_000
        self.frame_index = 0
        self.shaker_seen = False
        self.shaker_state = "none"
        self.renders_s: list[float] = []
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.wall_start = time.monotonic() + self.v["start_delay_s"]
        self.sim_target_s = 0.0
        self.started = False
        ParameterGuard(self, [p for p in PARAMS if p.name in LIVE_PARAMS], self.apply_live)
        self.create_timer(0.01, self.tick, clock=wall)
        self.create_timer(1.0, self.publish_diagnostics, clock=wall)
        self.get_logger().info(
            f"{self.rig.n} spinners, {self.v['output_mode']} mode, x{self.v['real_time_factor']} real time, "
            f"clock {'on' if self.pub_clock else 'off'}"
            + (f", camera realism {self.v['realism']}" if self.camera_mode else ""))

    def apply_live(self, changes: dict[str, Any]) -> None:
        """Apply accepted run-time parameter changes (the pacing keeps the present simulated time)."""
        if {"positions_x_mm", "positions_y_mm", "free_speeds_rad_s"} & set(changes):
            self.move_spinners(rig_params({**self.v, **changes}))  # ValueError (e.g. arms touching) refuses it
        if "real_time_factor" in changes:
            self.wall_start = time.monotonic() - self.sim_target_s / changes["real_time_factor"]
        self.v.update(changes)
        if ("frequency_hz" in changes or "gamma_g" in changes) and not self.shaker_seen:
            self.rig.set_drive(self.v["frequency_hz"], self.v["gamma_g"])
        if "noise_dn" in changes and self.camera_mode:
            self.renderer = FrameRenderer(self.camera, dataclasses.replace(self.renderer.style,
                                                                           noise_dn=changes["noise_dn"]),
                                          self.realism, self.rig.params)

    def move_spinners(self, params) -> None:
        """New centres or free speeds (a plan's sweep): the model rebuilt; angles, speeds, drive and time kept."""
        rig = SimRig(params, self.rig.assumption, self.v["method_torques"])
        rig.set_drive(self.rig.frequency_hz, self.rig.gamma_g)
        rig.t_s = self.rig.t_s
        rig.reset(self.rig.theta_rad, self.rig.omega_rad_s)
        self.rig = rig

    # --- inputs -------------------------------------------------------------------------
    def on_shaker(self, msg: ShakerState) -> None:
        if not self.v["follow_shaker"]:
            return
        self.shaker_seen = True
        f, gamma = measured_drive(msg.state, msg.measurement_valid, msg.frequency_hz, msg.gamma_meas_g,
                                  self.rig.frequency_hz)
        self.shaker_state = {0: "idle", 1: "ramping", 2: "holding", 3: "stopping", 4: "fault"}.get(msg.state, "?")
        try:
            self.rig.set_drive(f, gamma)
        except ValueError as exc:
            self.get_logger().warn(f"ignoring shaker/state: {exc}")

    def on_recorder_progress(self, msg: RecorderProgress) -> None:
        ns = stamp_to_ns(msg.clock_written)
        if ns:
            self.recorded_s = max(self.recorded_s, (ns - self.t0_ns) / 1e9)
        written = dict(zip(msg.topics, msg.written, strict=True))
        pairs = [p.split("<") for p in self.v["recorder_followers"] if "<" in p]
        lag = max((written.get(lead, 0) - written.get(f, 0) for f, lead in pairs if f in written), default=0)
        if lag <= self.v["recorder_follower_lag"] or lag < self.follower_lag:
            self.recorder_seen_wall = time.monotonic()  # progress: the recording or its slowest follower moved
        self.follower_lag = lag

    def _held_for_recorder(self, t_next: float) -> bool:
        """Whether ``t_next`` is too far ahead of what the recorder has written (wait for its progress, up to
        ``recorder_timeout_s`` of wall time without any)."""
        window = self.v["recorder_window_s"]
        followers_behind = self.follow_followers and self.follower_lag > self.v["recorder_follower_lag"]
        if window <= 0 or (t_next <= self.recorded_s + window and not followers_behind):
            return False
        if time.monotonic() - self.recorder_seen_wall > self.v["recorder_timeout_s"]:
            self.recorder_timeouts += 1
            self.recorder_seen_wall = time.monotonic()
            if followers_behind:  # a follower that does not catch up holds the clock no longer
                self.follow_followers = False
                self.get_logger().warn(f"a follower topic lags {self.follower_lag} messages in the recording "
                                       f"for {self.v['recorder_timeout_s']} s: no longer waiting for it")
            else:
                self.get_logger().warn(f"no recorder progress for {self.v['recorder_timeout_s']} s: going on")
            return False
        self.recorder_holds += 1
        return True

    def on_reset(self, req: ResetSim.Request, resp: ResetSim.Response) -> ResetSim.Response:
        try:
            self.rig.reset(np.asarray(req.theta_rad), np.asarray(req.omega_rad_s), bool(req.restart_time))
        except ValueError as exc:
            resp.success, resp.message = False, str(exc)
            return resp
        if req.restart_time:
            self.wall_start, self.sim_target_s = time.monotonic(), 0.0
        resp.success, resp.message = True, f"reset {self.rig.n} spinners at t = {self.rig.t_s:.3f} s"
        return resp

    # --- the simulation loop ------------------------------------------------------------
    def _subscribed_by_others(self, topic: str) -> bool:
        """Whether a node other than this one subscribes to ``topic`` (``topic@node``: that node does), and this
        node's own publisher of it (if any) has matched every such subscription: the graph can show a
        subscription a moment before the writer matches it, and a message published then is lost to it."""
        topic, _, node = topic.partition("@")
        name = self.resolve_topic_name(topic)
        others = [i for i in self.get_subscriptions_info_by_topic(name)
                  if (i.node_name, i.node_namespace) != (self.get_name(), self.get_namespace())]
        if not any(not node or i.node_name == node for i in others):
            return False
        return all(p.get_subscription_count() >= len(others) for p in self.publishers if p.topic_name == name)

    def _ready(self) -> bool:
        """True once the start delay is over and every awaited topic has a subscriber (or the wait timed out)."""
        now = time.monotonic()
        if now < self.wall_start:
            return False
        waiting = [t for t in self.v["wait_for_subscribers"] if t and not self._subscribed_by_others(t)]
        if waiting and now - self.wall_start < self.v["wait_timeout_s"]:
            return False
        if waiting:
            self.get_logger().warn(f"starting without subscribers on {waiting}")
        self.wall_start = now
        self.t0_ns = (time.time_ns() // 1_000_000) * 1_000_000  # simulated t = 0 is now, to the millisecond
        self.pub_clock_start.publish(ClockMsg(clock=ns_to_stamp(self.t0_ns)))
        self.started = True
        self.get_logger().info("simulated clock started")
        return True

    def tick(self) -> None:
        """Advance simulated time to real_time_factor x wall time, emitting clock and frames on the way."""
        if not self.started and not self._ready():
            return
        target = (time.monotonic() - self.wall_start) * self.v["real_time_factor"]
        step = self.v["clock_step_s"]
        frame_period = 1.0 / self.v["frame_rate_hz"]
        budget_end = time.monotonic() + 0.05  # stay responsive: at most 50 ms of work per tick
        hold_at = self.v["hold_at_s"]
        while self.sim_target_s + step <= target and time.monotonic() < budget_end:
            t_next = self.sim_target_s + step
            if (hold_at > 0 and t_next > hold_at + 1e-9) or self._held_for_recorder(t_next):
                self.wall_start = time.monotonic() - self.sim_target_s / self.v["real_time_factor"]
                return
            while (next_frame_t := self.frame_index * frame_period) <= t_next:  # frames may come faster than steps
                if not self.pacer.may_publish(time.monotonic()):  # held: the pacing restarts from here
                    self.wall_start = time.monotonic() - self.sim_target_s / self.v["real_time_factor"]
                    return
                self.rig.advance_to(max(next_frame_t, self.rig.t_s))
                self.publish_frame(next_frame_t)
                self.frame_index += 1
            self.rig.advance_to(t_next)
            self.sim_target_s = t_next
            if self.pub_clock is not None:
                self.pub_clock.publish(ClockMsg(clock=ns_to_stamp(self.stamp_ns(t_next))))

    def stamp_ns(self, t_s: float) -> int:
        return self.t0_ns + round(t_s * 1e9)

    def _states(self, header: Header, source: str, quality: float) -> SpinnerStateArray:
        msg = SpinnerStateArray(header=header, frame_index=self.frame_index, source=source)
        theta, omega = self.rig.theta_rad, self.rig.omega_rad_s
        for i, s in enumerate(self.rig.params.spinners):
            st = SpinnerState(id=i + 1, theta_rad=float(theta[i]), omega_rad_s=float(omega[i]), quality=quality,
                              status=SpinnerState.STATUS_OK, design=s.design, chirality=s.chirality)
            st.position_mm.x, st.position_mm.y = float(s.position_mm[0]), float(s.position_mm[1])
            msg.spinners.append(st)
        return msg

    def publish_frame(self, t_s: float) -> None:
        header = Header(stamp=ns_to_stamp(self.stamp_ns(t_s)), frame_id=self.v["frame_id"])
        self.pacer.published(self.stamp_ns(t_s))
        self.pub_truth.publish(self._states(header, "sim_ground_truth", 1.0))
        if not self.camera_mode:
            self.pub_state.publish(self._states(header, "sim_model", 1.0))
            return
        poses = [SpinnerPose(s.design, s.chirality, s.position_mm, float(th))
                 for s, th in zip(self.rig.params.spinners, self.rig.theta_rad, strict=True)]
        start = time.perf_counter()
        bath = BathState(self.rig.frequency_hz, self.rig.gamma_g, t_s)
        img = self.renderer.render(poses, self.frame_index, bath=bath)
        self.renders_s.append(time.perf_counter() - start)
        del self.renders_s[:-300]  # keep the recent render times only (diagnostics)
        if self.v["publish_raw"]:
            self.pub_image.publish(mono8_to_image(img, header))
        if self.v["publish_compressed"]:
            self.pub_png.publish(mono8_to_png(img, header))
        self.pub_info.publish(self.camera_info(header))

    def camera_info(self, header: Header) -> CameraInfo:
        """Pinhole model of the rendered camera: focal length in px per mm of bath at unit distance."""
        w, h, s = self.v["width_px"], self.v["height_px"], self.v["px_per_mm"]
        cu, cv = (w - 1) / 2.0, (h - 1) / 2.0
        return CameraInfo(header=header, width=w, height=h, distortion_model="plumb_bob", d=[0.0] * 5,
                          k=[s, 0.0, cu, 0.0, s, cv, 0.0, 0.0, 1.0], r=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
                          p=[s, 0.0, cu, 0.0, 0.0, s, cv, 0.0, 0.0, 0.0, 1.0, 0.0])

    def publish_diagnostics(self) -> None:
        lag = (time.monotonic() - self.wall_start) * self.v["real_time_factor"] - self.sim_target_s
        level = DIAG_OK if lag < 1.0 else DIAG_WARN
        renders = self.renders_s[-50:]
        values = {
            "sim_time_s": f"{self.rig.t_s:.3f}", "frames": self.frame_index,
            "drive_frequency_hz": self.rig.frequency_hz,
            "drive_gamma_g": f"{self.rig.gamma_g:.4f}", "following_shaker": self.shaker_seen,
            "shaker_state": self.shaker_state, "kernel_builds": self.rig.kernel_builds,
            "behind_real_time_factor_s": f"{lag:.3f}",
            "frames_in_flight": self.pacer.in_flight, "clock_holds": self.pacer.holds,
            "clock_hold_timeouts": self.pacer.timeouts,
            "recorder_holds": self.recorder_holds, "recorder_hold_timeouts": self.recorder_timeouts,
            "recorded_s": f"{self.recorded_s:.3f}", "recorder_follower_lag": self.follower_lag,
            "render_ms_mean": f"{1e3 * float(np.mean(renders)):.2f}" if renders else "n/a",
        }
        msg = "running" if level == DIAG_OK else f"falling behind by {lag:.1f} simulated s"
        arr = DiagnosticArray(header=Header(stamp=ns_to_stamp(self.stamp_ns(self.rig.t_s))))
        arr.status.append(diagnostic_status(f"{self.get_name()}: simulation", "spinner_sim", level, msg, values))
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Console script ``sim_node`` (``ros2 run spinner_sim sim_node``)."""
    end_process(run_node(SimNode, "spinner_sim", args))


if __name__ == "__main__":
    main()
