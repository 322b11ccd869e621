"""The shaker controller: one :meth:`ShakerController.step` per DAQ block, ROS-free.

Control law (one update per block, 20 Hz with 0.05 s blocks): the drive amplitude
is ``u = r x D(f) x c``, with r the ramped set point (g), D(f) the commissioning
map (V/g, feed-forward) and c a multiplicative correction. Each valid update
measures ``c_meas = u_bar / (gamma_meas x D(f))`` from the drive amplitude u_bar
actually played over the estimator's window (so the DAQ latency does not enter
the loop) and integrates ``c <- c (c_meas / c)^kappa``, the step clipped to
``1 +/- max_correction_step`` (rate limit). In steady state this is the
multiplicative integral update ``u <- u (r / gamma)^kappa``. Anti-windup: c is
frozen while the estimate is invalid and may not grow while the drive sits at its
limit.

Typical use (a ROS node does the same with a timer)::

    ctl = ShakerController(backend, config)
    ctl.start()
    ctl.set_drive(90.0, 1.6)
    while True:
        ctl.heartbeat()
        status = ctl.step()    # publish status
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shaker_bridge.backends.base import AcquiredBlock, BackendError, BackendStallError, ShakerBackend
from shaker_bridge.drive_map import DriveMap
from shaker_bridge.estimator import (
    ChannelFit,
    CombinedEstimate,
    SensorCalibration,
    combine,
    fast_amplitude_g,
    fit_harmonics,
    mains_separable,
    window_samples,
)
from shaker_bridge.faults import (
    Fault,
    FaultCode,
    FaultLimits,
    Warn,
    check_accel_loss,
    check_ceiling,
    check_channel_balance,
    check_clipping,
    check_disagreement,
    check_faraday,
    check_open_channel,
    check_open_loop,
)
from shaker_bridge.history import SampleRing
from shaker_bridge.ramps import SetpointRamp
from shaker_bridge.safety import SafetyCeiling
from shaker_bridge.states import ShakerState
from shaker_bridge.synthesis import DriveSynthesizer


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the controller needs besides the backend (units in the names).

    gain_exponent: kappa of the multiplicative integral update (0 < kappa <= 1).
    max_correction_step: rate limit of c per update (fraction).
    ramp_g_s: default set-point ramp rate; final_fraction of the target at slow_factor x it.
    stop_s: normal stop ramp; operator_stop_s: the quick stop of an operator (shaker/stop, spinner-lab
    stop), which starts with the next block written; abort_s: abort taper (raised cosine) to zero.
    hold_tolerance / hold_exit_tolerance: enter HOLDING within, leave beyond (fractions).
    hold_updates: consecutive updates within tolerance before HOLDING.
    freq_change_half_s: time to drop to half amplitude before a frequency switch.
    settle_after_switch_s: estimate ignored this long after a frequency switch or a gap.
    min_window_s: shortest estimator window (whole, even number of cycles).
    min_valid_g: below this measured amplitude the estimate does not drive c.
    fast_window_s: newest-data segment used for sensor-loss checks.
    mains_hz: pickup line fitted when separable; None to never fit it.
    drive_limit_v: None uses the backend's limit.
    """

    calibration: SensorCalibration
    drive_map: DriveMap
    ceiling: SafetyCeiling
    limits: FaultLimits = field(default_factory=FaultLimits)
    gain_exponent: float = 0.5
    max_correction_step: float = 0.02
    ramp_g_s: float = 0.2
    final_fraction: float = 0.02
    slow_factor: float = 0.1
    stop_s: float = 2.0
    operator_stop_s: float = 0.02
    abort_s: float = 0.02
    hold_tolerance: float = 0.002
    hold_exit_tolerance: float = 0.01
    hold_updates: int = 3
    freq_change_half_s: float = 0.5
    settle_after_switch_s: float = 0.05
    min_window_s: float = 0.1
    min_valid_g: float = 0.02
    fast_window_s: float = 0.02
    mains_hz: float | None = 50.0
    drive_limit_v: float | None = None

    def __post_init__(self) -> None:
        if not 0 < self.gain_exponent <= 1:
            raise ValueError(f"gain_exponent must be in (0, 1], got {self.gain_exponent!r}")
        if not self.max_correction_step > 0:
            raise ValueError(f"max_correction_step must be > 0, got {self.max_correction_step!r}")
        for name in ("ramp_g_s", "stop_s", "operator_stop_s", "abort_s", "freq_change_half_s", "min_window_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("abort_s", "operator_stop_s"):
            if not getattr(self, name) <= 0.2:
                raise ValueError(f"{name} must be <= 0.2 s, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class ChannelStatus:
    """Per-sensor figures of one update (calibrated g, phase vs the drive, THD and SNR, time-domain peak)."""

    gamma_g: float
    phase_rad: float
    thd: float
    snr_db: float
    peak_g: float
    subharmonic_ratio: float


@dataclass(frozen=True)
class StatusRecord:
    """What one step reports (a node publishes it as shaker/state). NaN where not measured."""

    t_s: float
    state: ShakerState
    frequency_hz: float
    gamma_target_g: float
    gamma_set_g: float
    gamma_meas_g: float
    gamma_true_g: float
    channels: tuple[ChannelStatus, ...]
    rocking: float
    phase_diff_deg: float
    faraday_ratio: float
    drive_v: float
    drive_correction: float
    estimate_valid: bool
    fault: FaultCode
    fault_reason: str
    warnings: tuple[Warn, ...]

    def to_row(self) -> dict[str, object]:
        """Flat dict for the CSV log (column names fixed by the issue come first)."""
        row: dict[str, object] = {
            "t_s": self.t_s,
            "state": self.state.value,
            "gamma_set_g": self.gamma_set_g,
            "gamma_meas_g": self.gamma_meas_g,
            "gamma_true_g": self.gamma_true_g,
            "drive": self.drive_v,
            "fault": self.fault.value,
            "frequency_hz": self.frequency_hz,
            "gamma_target_g": self.gamma_target_g,
            "rocking": self.rocking,
            "phase_diff_deg": self.phase_diff_deg,
            "faraday_ratio": self.faraday_ratio,
            "drive_correction": self.drive_correction,
            "estimate_valid": int(self.estimate_valid),
        }
        for i, ch in enumerate(self.channels):
            row[f"gamma{i + 1}_g"] = ch.gamma_g
            row[f"phase{i + 1}_rad"] = ch.phase_rad
            row[f"thd{i + 1}"] = ch.thd
            row[f"snr{i + 1}_db"] = ch.snr_db
            row[f"peak{i + 1}_g"] = ch.peak_g
        row["warnings"] = ";".join(w.value for w in self.warnings)
        row["fault_reason"] = self.fault_reason
        return row


_NAN_CHANNEL = ChannelStatus(math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)


class ShakerController:
    """Hold the bath's peak acceleration at a set point through a :class:`ShakerBackend`.

    Not thread-safe: call all methods from one thread (a node's executor), except :meth:`request_stop`.
    """

    def __init__(self, backend: ShakerBackend, config: ControllerConfig) -> None:
        self.backend = backend
        self.config = config
        self.fs = backend.sample_rate_hz
        self.n = backend.block_size
        self.dt_s = backend.block_s
        self.drive_limit_v = min(backend.drive_limit_v, config.drive_limit_v or math.inf)
        self._synth = DriveSynthesizer(self.fs)
        f_min = float(config.drive_map.f_hz[0])
        cap = int(self.fs * (config.min_window_s + 2.0 / f_min)) + 8 * self.n
        self._inputs = SampleRing(3, cap)  # calibrated g of both sensors, sim truth
        self._drive = SampleRing(2, cap)  # drive phase (cycles), envelope (V)
        self._ramp = SetpointRamp(config.ramp_g_s, config.final_fraction, config.slow_factor)
        self.state = ShakerState.IDLE
        self.fault: Fault | None = None
        self.correction = 1.0
        self.f_hz = float(config.drive_map.f_hz[0])
        self._pending: tuple[float, float, float | None] | None = None  # frequency change in progress
        self._half_from_g = 0.0
        self._half_t_s = 0.0
        self._valid_from = 0  # first sample of clean data (after a switch or gap)
        self._in_tol = 0
        self._stop_from_v = 0.0
        self._stop_t_s = 0.0
        self._stop_over_s = config.stop_s
        self._stop_request: float | None = None
        self._next_amp_v = 0.0
        self._next_transition: int | None = None
        self._last_heartbeat_s = 0.0
        self._needs_recover = False
        self._have_truth = False
        self._faraday_count = 0
        self.last_block: AcquiredBlock | None = None  # newest raw input block (for shaker/accel)

    # -- commands -------------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        """Sample-clock time (s) of the latest processed data."""
        return self.backend.time_s

    def start(self) -> None:
        """Start the backend from rest."""
        self.backend.start()
        self._last_heartbeat_s = self.t_s

    def heartbeat(self, t_s: float | None = None) -> None:
        """Record a command heartbeat at sample-clock time t_s (default: now)."""
        self._last_heartbeat_s = self.t_s if t_s is None else float(t_s)

    def set_drive(self, f_hz: float, gamma_g: float, ramp_g_s: float | None = None) -> tuple[bool, str]:
        """Request a set point; returns (accepted, reason). Refused during FAULT, outside maps or ceiling.

        It supersedes a stop requested before it (:meth:`request_stop`) and not yet applied.
        """
        self._stop_request = None
        if self.state is ShakerState.FAULT:
            return False, f"fault latched ({self.fault.code.value if self.fault else '?'}): reset_fault() first"
        if not (math.isfinite(f_hz) and f_hz > 0):
            return False, f"f_hz must be a positive number, got {f_hz!r}"
        if not (math.isfinite(gamma_g) and gamma_g > 0):
            return False, f"gamma_g must be > 0 (use stop() for zero), got {gamma_g!r}"
        if ramp_g_s is not None and not (math.isfinite(ramp_g_s) and ramp_g_s > 0):
            return False, f"ramp_g_s must be > 0, got {ramp_g_s!r}"
        if not self.config.drive_map.covers(f_hz):
            m = self.config.drive_map
            return False, f"f_hz={f_hz:.4g} outside the drive map {m.f_hz[0]:.4g}..{m.f_hz[-1]:.4g} Hz"
        ok, reason = self.config.ceiling.check_setpoint(f_hz, gamma_g)
        if not ok:
            return False, reason
        rate = self.config.ramp_g_s if ramp_g_s is None else ramp_g_s
        self.heartbeat()
        running = self._synth.amplitude_v > 0 and self.state is not ShakerState.IDLE
        if self.state is ShakerState.STOPPING:  # resume from where the stop ramp has got to
            self._ramp.value_g = self._synth.amplitude_v / (self.config.drive_map(self.f_hz) * self.correction)
        if running and f_hz != self.f_hz:
            self._pending = (f_hz, gamma_g, rate)
            self._half_from_g = self._ramp.value_g
            self._half_t_s = self.t_s
            self._ramp.set_target(self._ramp.value_g, rate)
            self.state = ShakerState.RAMPING
            return True, "accepted: dropping to half amplitude for the frequency change"
        if not running:
            self.f_hz = float(f_hz)
            self._ramp.value_g = 0.0
            self._valid_from = self.backend.next_write_sample
        self._pending = None
        self._ramp.set_target(gamma_g, rate)
        self.state = ShakerState.RAMPING
        self._in_tol = 0
        return True, "accepted"

    def stop(self, within_s: float | None = None) -> tuple[bool, str]:
        """Ramp the drive to zero, then IDLE: over stop_s (normal stop), or over ``within_s`` starting with
        the very next block written (an operator's quick stop; a stop in progress may be made quicker)."""
        if within_s is not None and not (math.isfinite(within_s) and within_s > 0):
            return False, f"within_s must be > 0, got {within_s!r}"
        quicker = self.state is ShakerState.STOPPING and within_s is not None and within_s < self._stop_over_s
        if self.state in (ShakerState.RAMPING, ShakerState.HOLDING) or quicker:
            self.state = ShakerState.STOPPING
            self._stop_from_v = self._synth.amplitude_v
            self._stop_t_s = self.t_s
            self._stop_over_s = self.config.stop_s if within_s is None else float(within_s)
            self._pending = None
            if within_s is not None:  # replace the block already planned at the old amplitude
                frac = max(0.0, 1.0 - self.dt_s / within_s)
                self._next_amp_v = self._stop_from_v * frac
                self._next_transition = None if frac > 0 else max(1, round(within_s * self.fs))
            return True, "stopping"
        return True, f"nothing to stop ({self.state.value})"

    def request_stop(self, within_s: float) -> None:
        """Thread-safe: ask for ``stop(within_s)``; the running (or next) step applies it before it plans the
        next block, so another thread need not wait for the DAQ read in progress."""
        self._stop_request = float(within_s)

    def _apply_stop_request(self) -> None:
        within_s, self._stop_request = self._stop_request, None
        if within_s is not None:
            self.stop(within_s=within_s)

    def abort(self, reason: str) -> None:
        """Cut the drive to zero within abort_s and latch FAULT with code ABORT."""
        self._latch(Fault(FaultCode.ABORT, reason or "abort requested", self.t_s))

    def reset_fault(self) -> tuple[bool, str]:
        """Leave FAULT for IDLE once the drive is at zero (restarts a halted backend)."""
        if self.state is not ShakerState.FAULT:
            return True, f"no fault latched ({self.state.value})"
        if self._synth.amplitude_v > 0:
            return False, "drive not yet at zero"
        if self._needs_recover:
            try:
                self.backend.recover()
            except BackendError as exc:
                return False, f"backend did not recover: {exc}"
            self._needs_recover = False
        self.fault = None
        self.state = ShakerState.IDLE
        self._ramp.value_g = self._ramp.target_g = 0.0
        self._faraday_count = self._in_tol = 0
        return True, "fault reset"

    # -- the block loop ---------------------------------------------------------------------
    def step(self) -> StatusRecord:
        """Write one drive block, read one input block, update estimate, faults, state and drive."""
        n = self.n
        if self._needs_recover and self.state is ShakerState.FAULT:
            try:
                self.backend.recover()
                self._needs_recover = False
            except BackendError:
                pass
        self._apply_stop_request()
        db = self._synth.next_block(n, self.f_hz, self._next_amp_v, self._next_transition)
        write_at = self.backend.next_write_sample
        t_block = self.backend.time_s
        try:
            blk = self.backend.exchange(np.clip(db.drive_v, -self.drive_limit_v, self.drive_limit_v))
        except BackendError as exc:
            return self._on_backend_error(exc, t_block)
        self._apply_stop_request()  # one that came while the DAQ was read acts on the next block
        self.last_block = blk
        self._drive.write(write_at, np.vstack([db.phase_cycles, db.envelope_v]))
        g = self.config.calibration.to_g(blk.samples_v)
        truth = blk.truth["accel_g"] if blk.truth is not None else np.full(n, np.nan)
        self._have_truth = blk.truth is not None
        self._inputs.write(blk.start_sample, np.vstack([g, truth]))
        end = blk.start_sample + n
        t_s = end / self.fs
        warnings: list[Warn] = []
        fault: Fault | None = None
        running = self.state in (ShakerState.RAMPING, ShakerState.HOLDING, ShakerState.STOPPING)

        # time-domain checks on the newest block (always)
        peak = np.max(np.abs(g - g.mean(axis=1, keepdims=True)), axis=1)
        fault = check_open_channel(blk.open_channel, t_s) or check_clipping(
            blk.samples_v, blk.ai_range_v, self.config.limits, t_s
        )
        if fault is None and running:
            fault = check_ceiling(peak, self.config.ceiling.trip_g(self.f_hz), t_s)

        # least-squares estimate over whole cycles
        w = window_samples(self.fs, self.f_hz, self.config.min_window_s)
        start = end - w
        valid_window = start >= self._valid_from + int(self.config.settle_after_switch_s * self.fs)
        est: CombinedEstimate | None = None
        gamma_true = math.nan
        u_bar = math.nan
        if valid_window:
            x = self._inputs.read(start, w)
            phase, env = self._drive.read(start, w)
            tt = (start + np.arange(w)) / self.fs
            mains = self.config.mains_hz if mains_separable(self.f_hz, w / self.fs, self.config.mains_hz) else None
            fits = fit_harmonics(x if self._have_truth else x[:2], phase, tt, mains, peak_tail=n)
            est = combine(fits[:2])
            u_bar = float(env.mean())
            if self._have_truth:
                gamma_true = fits[2].gamma_g
        d_per_g = self.config.drive_map(self.f_hz)
        valid = bool(
            est is not None
            and est.gamma_g > self.config.min_valid_g
            and min(c.snr_db for c in est.channels) > self.config.limits.min_snr_db
        )
        if est is not None and est.gamma_g > self.config.min_valid_g and not valid:
            warnings.append(Warn.LOW_SNR)

        if fault is None and running:
            nf = min(n, max(int(self.config.fast_window_s * self.fs), round(2 * self.fs / self.f_hz)))
            if end - nf >= self._valid_from:
                env_fast = self._drive.read(end - nf, nf)[1]
                predicted = float(env_fast.mean()) / (d_per_g * self.correction)
                fault = check_accel_loss(fast_amplitude_g(g[:, -nf:]), predicted, self.config.limits, t_s)
        channels_ok = bool(
            est is not None
            and max(c.gamma_g for c in est.channels) > self.config.min_valid_g
            and max(c.snr_db for c in est.channels) > self.config.limits.min_snr_db
        )
        if fault is None and running and channels_ok:
            fault = check_channel_balance(est, self.config.limits, t_s)
            if fault is None:
                fault, wd = check_disagreement(est, self.config.limits, t_s)
                warnings += wd
            if fault is None:
                fault, wf = check_faraday(est, self.config.limits, t_s)
                warnings += wf
                self._faraday_count = self._faraday_count + 1 if fault is not None else 0
                if fault is not None and self._faraday_count < self.config.limits.faraday_updates:
                    fault = None
        if fault is None and running and valid and u_bar / d_per_g > self.config.limits.min_predicted_g:
            fault = check_open_loop(u_bar / (est.gamma_g * d_per_g), self.config.limits, t_s)
        hb = self.config.limits.heartbeat_timeout_s
        if fault is None and hb is not None and self.state in (ShakerState.RAMPING, ShakerState.HOLDING):
            if t_s - self._last_heartbeat_s > hb:
                silent_s = t_s - self._last_heartbeat_s
                fault = Fault(FaultCode.HEARTBEAT_LOST, f"no command heartbeat for {silent_s:.2f} s", t_s)
        if fault is not None:
            self._latch(fault)
        elif self.state is ShakerState.FAULT:
            self._refine_fault(g, end, t_s)

        saturated = self._update(t_s, est if valid else None, u_bar, d_per_g)
        if saturated:
            warnings.append(Warn.DRIVE_SATURATION)
        if self.state is ShakerState.HOLDING and est is not None and valid:
            if abs(est.gamma_g - self._ramp.value_g) > self.config.hold_exit_tolerance * self._ramp.value_g:
                self.state = ShakerState.RAMPING
                self._in_tol = 0
                warnings.append(Warn.LOST_HOLD)
        return self._record(t_s, est, gamma_true, valid, tuple(dict.fromkeys(warnings)))

    # -- internals ----------------------------------------------------------------------------
    def _latch(self, fault: Fault) -> None:
        if self.state is not ShakerState.FAULT:
            self.fault = fault
        self.state = ShakerState.FAULT
        self._pending = None
        self._ramp.value_g = 0.0  # the set point in force is zero; gamma_target_g keeps the request
        self._next_amp_v = 0.0
        self._next_transition = max(1, round(self.config.abort_s * self.fs))

    def _refine_fault(self, g: np.ndarray, end: int, t_s: float) -> None:
        """One update after a disagreement fault, name it better from the newest block alone.

        A sensor flipping sign or dying mid-window first shows as a disagreement; the
        next block (still at full drive: the cut plays one latency later) tells which.
        """
        f = self.fault
        if f is None or f.code is not FaultCode.SENSOR_DISAGREE or not 0 < t_s - f.t_s <= self.dt_s * 1.5:
            return
        phase = self._drive.read(end - self.n, self.n)[0]
        est = combine(fit_harmonics(g, phase))
        better = check_channel_balance(est, self.config.limits, f.t_s) or check_disagreement(
            est, self.config.limits, f.t_s
        )[0]
        if better is not None and better.code is not FaultCode.SENSOR_DISAGREE:
            self.fault = Fault(better.code, f"{better.reason} (first seen as: {f.reason})", f.t_s)

    def _on_backend_error(self, exc: BackendError, t_block: float) -> StatusRecord:
        code = FaultCode.DAQ_STALL if isinstance(exc, BackendStallError) else FaultCode.DAQ_ERROR
        self._latch(Fault(code, f"{type(exc).__name__}: {exc}", t_block + self.dt_s))
        self._synth.amplitude_v = 0.0  # the hardware halted its output at zero volts
        self._needs_recover = True
        self._valid_from = self.backend.next_write_sample + self.n
        return self._record(self.backend.time_s, None, math.nan, False, ())

    def _update(self, t_s: float, est: CombinedEstimate | None, u_bar: float, d_per_g: float) -> bool:
        """Advance ramp, state and correction; plan the next block's amplitude. Returns saturation."""
        cfg = self.config
        self._next_transition = None
        if self.state is ShakerState.FAULT:
            self._next_amp_v = 0.0
            self._next_transition = max(1, round(cfg.abort_s * self.fs))
            return False
        if self.state is ShakerState.IDLE:
            self._next_amp_v = 0.0
            return False
        if self.state is ShakerState.STOPPING:
            frac = max(0.0, 1.0 - (t_s + self.dt_s - self._stop_t_s) / self._stop_over_s)
            self._next_amp_v = self._stop_from_v * frac
            self._ramp.value_g = self._next_amp_v / (d_per_g * self.correction)
            if self._synth.amplitude_v == 0.0 and frac == 0.0:
                self.state = ShakerState.IDLE
                self._ramp.value_g = self._ramp.target_g = 0.0
            return False
        saturated = self._synth.amplitude_v >= self.drive_limit_v * (1 - 1e-9)
        if est is not None:
            c_meas = u_bar / (est.gamma_g * d_per_g)
            step = (c_meas / self.correction) ** cfg.gain_exponent
            step = min(max(step, 1.0 / (1.0 + cfg.max_correction_step)), 1.0 + cfg.max_correction_step)
            if not (saturated and step > 1.0):
                self.correction *= step
        self._advance_setpoint(t_s)
        u = self._ramp.value_g * self.config.drive_map(self.f_hz) * self.correction
        if u > self.drive_limit_v:
            u, saturated = self.drive_limit_v, True
        self._next_amp_v = u
        if self.state is ShakerState.RAMPING and self._pending is None and self._ramp.done and est is not None:
            within = abs(est.gamma_g - self._ramp.value_g) <= cfg.hold_tolerance * self._ramp.value_g
            self._in_tol = self._in_tol + 1 if within else 0
            if self._in_tol >= cfg.hold_updates:
                self.state = ShakerState.HOLDING
        return saturated

    def _advance_setpoint(self, t_s: float) -> None:
        if self._pending is None:
            self._ramp.advance(self.dt_s)
            return
        f_new, gamma_new, rate = self._pending
        frac = min(1.0, (t_s + self.dt_s - self._half_t_s) / self.config.freq_change_half_s)
        self._ramp.value_g = self._half_from_g * (1.0 - 0.5 * frac)
        if frac >= 1.0:  # at half amplitude: switch phase-continuously, re-converge from below
            self.f_hz = f_new
            self._valid_from = self.backend.next_write_sample
            self._pending = None
            self._in_tol = 0
            self._ramp.set_target(gamma_new, rate)

    def _record(
        self, t_s: float, est: CombinedEstimate | None, gamma_true: float, valid: bool, warnings: tuple[Warn, ...]
    ) -> StatusRecord:
        chans: tuple[ChannelStatus, ...]
        if est is None:
            chans = (_NAN_CHANNEL, _NAN_CHANNEL)
        else:
            chans = tuple(_channel_status(c) for c in est.channels)
        return StatusRecord(
            t_s=t_s,
            state=self.state,
            frequency_hz=self.f_hz,
            gamma_target_g=self._ramp.target_g,
            gamma_set_g=self._ramp.value_g,
            gamma_meas_g=est.gamma_g if est is not None else math.nan,
            gamma_true_g=gamma_true,
            channels=chans,
            rocking=est.rocking if est is not None else math.nan,
            phase_diff_deg=math.degrees(est.phase_diff_rad) if est is not None else math.nan,
            faraday_ratio=est.subharmonic_ratio if est is not None else math.nan,
            drive_v=self._synth.amplitude_v,
            drive_correction=self.correction,
            estimate_valid=valid,
            fault=self.fault.code if self.fault else FaultCode.NONE,
            fault_reason=self.fault.reason if self.fault else "",
            warnings=warnings,
        )


def _channel_status(c: ChannelFit) -> ChannelStatus:
    return ChannelStatus(c.gamma_g, c.phase_rad, c.thd, c.snr_db, c.peak_g, c.subharmonic_ratio)
