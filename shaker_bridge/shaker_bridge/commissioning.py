"""Commissioning the shaker: the drive-per-g map at safe low drive, with the fault table active (ROS-free).

Sequence (one DAQ block at a time, like the controller):

1. **Rest** (``rest_s``, zero drive): each sensor's noise floor (RMS, g) and mean; both
   must read a plausible rest (:func:`check_rest`) -- an unplugged or dead sensor is
   far quieter than its twin.
2. **Probe** at the first frequency with ``probe_drive_v``: a first drive per g.
3. **Sweep** the frequencies in ascending order (but those on the mains line,
   :meth:`CommissionSettings.skipped_f_hz`) at the drive that gives about
   ``min(gamma_g, ceiling_fraction x the ceiling)`` by the previous point's drive
   per g: the amplitude follows a raised-cosine ramp over ``ramp_s``, frequency
   switches are phase-continuous, ``settle_s`` of settling, then a least-squares fit
   over a whole, even number of cycles of at least ``measure_s``: per sensor
   amplitude, phase, THD, SNR; the phasor mean gives the drive per g (what the
   controller's feed-forward uses).
4. **Ramp down** to zero over ``ramp_s``.

Every block runs the controller's checks (:mod:`shaker_bridge.faults`): open channel,
ADC clipping, the safety ceiling's trip level, a sensor far below the drive's
prediction; every measurement adds channel balance, amplitude/phase disagreement and
polarity, with the same :class:`FaultLimits`. A fault, a DAQ error or a stop request
tapers the drive to zero within ``abort_s`` and raises :class:`CommissioningAborted`
carrying the reason and the points measured so far.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from shaker_bridge.backends.base import BackendError, ShakerBackend
from shaker_bridge.drive_map import DriveMap
from shaker_bridge.estimator import (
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
    check_accel_loss,
    check_ceiling,
    check_channel_balance,
    check_clipping,
    check_disagreement,
    check_open_channel,
)
from shaker_bridge.safety import SafetyCeiling
from shaker_bridge.synthesis import DriveSynthesizer


@dataclass(frozen=True)
class RestLimits:
    """What a sensor at rest may read: largest |mean| (g), largest RMS noise (g), and the least
    RMS ratio to its twin (a disconnected sensor reads far less noise than a live one)."""

    max_mean_g: float = 0.1
    max_noise_g: float = 0.05
    min_noise_ratio: float = 0.3


@dataclass(frozen=True)
class CommissionSettings:
    """The sweep: frequencies (Hz), aimed acceleration (g peak), drives (V), durations (s).

    Each point aims at ``min(gamma_g, ceiling_fraction x the safety ceiling there)``;
    ``max_drive_v`` caps the drive whatever the map says (a weak plant is reported, not forced).
    """

    f_hz: tuple[float, ...]
    gamma_g: float = 0.2
    ceiling_fraction: float = 0.5
    probe_drive_v: float = 0.05
    max_drive_v: float = 2.0
    ramp_s: float = 0.5
    settle_s: float = 0.5
    measure_s: float = 0.5
    rest_s: float = 1.0
    abort_s: float = 0.02
    mains_hz: float | None = 50.0
    limits: FaultLimits = field(default_factory=FaultLimits)
    rest: RestLimits = field(default_factory=RestLimits)

    def skipped_f_hz(self) -> tuple[float, ...]:
        """Frequencies within two resolution bins (2 / measure_s) of the mains line: its pickup would sit on the
        fundamental and bias the sensors' agreement (the map interpolates across them)."""
        if self.mains_hz is None:
            return ()
        return tuple(f for f in self.f_hz if abs(f - self.mains_hz) < 2.0 / self.measure_s)

    def __post_init__(self) -> None:
        f = np.asarray(self.f_hz, float)
        if f.ndim != 1 or f.size < 2 or np.any(np.diff(f) <= 0) or not np.all(f > 0):
            raise ValueError(f"f_hz must be >= 2 increasing positive frequencies, got {self.f_hz!r}")
        for name in ("gamma_g", "probe_drive_v", "max_drive_v", "ramp_s", "measure_s", "rest_s", "abort_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not 0 < self.ceiling_fraction <= 1:
            raise ValueError(f"ceiling_fraction must be in (0, 1], got {self.ceiling_fraction!r}")
        if not self.settle_s >= 0:
            raise ValueError(f"settle_s must be >= 0, got {self.settle_s!r}")
        if len(self.f_hz) - len(self.skipped_f_hz()) < 2:
            raise ValueError(f"f_hz leaves fewer than 2 frequencies away from the mains line {self.mains_hz} Hz")
        if self.probe_drive_v > self.max_drive_v:
            raise ValueError(f"probe_drive_v={self.probe_drive_v} exceeds max_drive_v={self.max_drive_v}")


@dataclass(frozen=True)
class CommissionPoint:
    """One frequency: drive (V), measured phasor-mean acceleration (g), drive per g (V/g), per-sensor
    amplitude (g), phase against the drive (rad), THD and SNR (dB), their amplitude ratio (sensor 2 /
    sensor 1), phase difference (deg) and rocking, and the sample-clock time (s) of the window's centre."""

    f_hz: float
    drive_v: float
    gamma_g: float
    drive_per_g_v_per_g: float
    sensor_gamma_g: tuple[float, float]
    sensor_phase_rad: tuple[float, float]
    thd: tuple[float, float]
    snr_db: tuple[float, float]
    amplitude_ratio: float
    phase_diff_deg: float
    rocking: float
    t_s: float


@dataclass(frozen=True)
class CommissionResult:
    """The sweep's outcome: the points, and each sensor's noise floor (RMS g) and mean (g) at rest."""

    points: tuple[CommissionPoint, ...]
    noise_floor_g: tuple[float, float]
    rest_mean_g: tuple[float, float]

    def drive_map(self) -> DriveMap:
        """The measured drive-per-g map."""
        return DriveMap(np.array([p.f_hz for p in self.points]), np.array([p.drive_per_g_v_per_g
                                                                           for p in self.points]))

    def summary(self) -> dict[str, float]:
        """Worst figures over the sweep: amplitude disagreement (fraction), phase difference (deg), THD, SNR."""
        pts = self.points
        return {
            "max_amplitude_disagreement": max(abs(p.amplitude_ratio - 1.0) for p in pts),
            "max_phase_diff_deg": max(abs(p.phase_diff_deg) for p in pts),
            "max_thd": max(max(p.thd) for p in pts),
            "min_snr_db": min(min(p.snr_db) for p in pts),
        }

    def to_dict(self) -> dict[str, object]:
        """Plain YAML-ready dict (floats, lists)."""
        return {"noise_floor_g": list(self.noise_floor_g), "rest_mean_g": list(self.rest_mean_g),
                "summary": self.summary(),
                "points": [{k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(p).items()}
                           for p in self.points]}


class CommissioningAborted(RuntimeError):
    """The sweep stopped at zero drive before its end: why (a fault, a DAQ error, a stop request)."""

    def __init__(self, reason: str, fault: Fault | None, points: tuple[CommissionPoint, ...]) -> None:
        super().__init__(reason)
        self.reason, self.fault, self.points = reason, fault, points


def check_rest(samples_g: np.ndarray, limits: RestLimits = RestLimits()) -> list[str]:
    """Why two sensors' zero-drive samples (2, n) in g do not look like two live sensors at rest ([] if fine)."""
    mean = samples_g.mean(axis=1)
    rms = samples_g.std(axis=1)
    problems = []
    for c in range(2):
        if abs(mean[c]) > limits.max_mean_g:
            problems.append(f"sensor {c} reads {mean[c]:+.4g} g at rest (limit {limits.max_mean_g:g} g)")
        if rms[c] > limits.max_noise_g:
            problems.append(f"sensor {c} noise {rms[c]:.3g} g RMS at rest (limit {limits.max_noise_g:g} g)")
    lo = int(np.argmin(rms))
    if rms[lo] < limits.min_noise_ratio * rms[1 - lo]:
        problems.append(f"sensor {lo} is nearly silent at rest ({rms[lo]:.2g} g RMS against {rms[1 - lo]:.2g} g "
                        "of the other): disconnected or dead?")
    return problems


class _Sweep:
    """The block loop: synthesis, exchange, checks, aligned history of drive phase and inputs."""

    def __init__(self, backend: ShakerBackend, settings: CommissionSettings, calibration: SensorCalibration,
                 ceiling: SafetyCeiling, stop_requested: Callable[[], str | None]) -> None:
        self.b, self.s, self.cal, self.ceiling = backend, settings, calibration, ceiling
        self.stop_requested = stop_requested
        self.n, self.lead, self.fs = backend.block_size, backend.latency_blocks, backend.sample_rate_hz
        self.synth = DriveSynthesizer(self.fs)
        self.drive_hist: list[tuple[np.ndarray, np.ndarray]] = []  # (phase, envelope) per written block
        self.inputs: list[np.ndarray] = []  # calibrated g per input block
        self.points: list[CommissionPoint] = []
        self.f_hz = float(settings.f_hz[0])
        self.vpg: float | None = None  # drive per g of the newest point

    def played(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(phase, envelope) of the drive played during input block k."""
        j = k - self.lead
        return self.drive_hist[j] if j >= 0 else (np.zeros(self.n), np.zeros(self.n))

    def block(self, amp_v: float, transition: int | None = None) -> np.ndarray:
        """Write one block at amplitude ``amp_v``, read one, run the per-block checks; returns its g."""
        reason = self.stop_requested()
        if reason:
            self.abort(reason, None)
        db = self.synth.next_block(self.n, self.f_hz, amp_v, transition)
        try:
            blk = self.b.exchange(db.drive_v)
        except BackendError as exc:
            fault = Fault(FaultCode.DAQ_ERROR, f"{type(exc).__name__}: {exc}", self.b.time_s)
            raise CommissioningAborted(f"DAQ failed (its output halts at zero): {exc}", fault,
                                       tuple(self.points)) from exc
        self.drive_hist.append((db.phase_cycles, db.envelope_v))
        g = self.cal.to_g(blk.samples_v)
        self.inputs.append(g)
        k = len(self.inputs) - 1
        t_s = (blk.start_sample + self.n) / self.fs
        fault = check_open_channel(blk.open_channel, t_s) or check_clipping(blk.samples_v, blk.ai_range_v,
                                                                             self.s.limits, t_s)
        env = self.played(k)[1]
        if fault is None and env.max() > 0:
            peak = np.max(np.abs(g - g.mean(axis=1, keepdims=True)), axis=1)
            fault = check_ceiling(peak, self.ceiling.trip_g(self.f_hz), t_s)
            if fault is None and self.vpg is not None:
                nf = min(self.n, max(int(0.02 * self.fs), round(2 * self.fs / self.f_hz)))
                predicted = float(env[-nf:].mean()) / self.vpg
                fault = check_accel_loss(fast_amplitude_g(g[:, -nf:]), predicted, self.s.limits, t_s)
        if fault is not None:
            self.abort(f"fault {fault.code.value}: {fault.reason}", fault)
        return g

    def ramp(self, to_v: float, duration_s: float) -> None:
        """Raised-cosine ramp of the amplitude to ``to_v`` over ``duration_s`` (whole blocks)."""
        a0 = self.synth.amplitude_v
        k = max(1, math.ceil(duration_s / self.b.block_s))
        for i in range(1, k + 1):
            self.block(a0 + (to_v - a0) * (0.5 - 0.5 * math.cos(math.pi * i / k)))

    def hold(self, duration_s: float) -> None:
        """Keep the amplitude for ``duration_s`` (whole blocks)."""
        for _ in range(math.ceil(duration_s / self.b.block_s)):
            self.block(self.synth.amplitude_v)

    def measure(self) -> CommissionPoint:
        """Fit the newest whole-cycle window (held amplitude) and check the sensors' agreement."""
        w = window_samples(self.fs, self.f_hz, self.s.measure_s)
        nblk = math.ceil(w / self.n) + 1
        for _ in range(nblk + self.lead):
            self.block(self.synth.amplitude_v)
        ks = range(len(self.inputs) - nblk, len(self.inputs))
        x = np.concatenate([self.inputs[k] for k in ks], axis=1)[:, -w:]
        phase = np.concatenate([self.played(k)[0] for k in ks])[-w:]
        env = np.concatenate([self.played(k)[1] for k in ks])[-w:]
        end_s = self.b.time_s
        t = end_s - (w - np.arange(w)) / self.fs
        mains = self.s.mains_hz if mains_separable(self.f_hz, w / self.fs, self.s.mains_hz) else None
        fits = fit_harmonics(x, phase, t, mains)
        est = combine(fits)
        fault = check_channel_balance(est, self.s.limits, end_s) or check_disagreement(est, self.s.limits, end_s)[0]
        if fault is not None:
            self.abort(f"fault {fault.code.value}: {fault.reason} at {self.f_hz:g} Hz", fault)
        drive_v = float(env.mean())
        p1, p2 = fits[0].phasor_g, fits[1].phasor_g
        point = CommissionPoint(
            f_hz=self.f_hz, drive_v=drive_v, gamma_g=est.gamma_g, drive_per_g_v_per_g=drive_v / est.gamma_g,
            sensor_gamma_g=(fits[0].gamma_g, fits[1].gamma_g), sensor_phase_rad=(fits[0].phase_rad, fits[1].phase_rad),
            thd=(fits[0].thd, fits[1].thd), snr_db=(fits[0].snr_db, fits[1].snr_db), amplitude_ratio=abs(p2) / abs(p1),
            phase_diff_deg=math.degrees(est.phase_diff_rad), rocking=est.rocking, t_s=end_s - 0.5 * w / self.fs)
        self.vpg = point.drive_per_g_v_per_g
        return point

    def abort(self, reason: str, fault: Fault | None) -> None:
        """Taper to zero within abort_s, play the queued blocks out, raise CommissioningAborted."""
        self.stop_requested = lambda: None
        taper = max(1, round(self.s.abort_s * self.fs))
        try:
            for _ in range(1 + self.lead + 1):
                db = self.synth.next_block(self.n, self.f_hz, 0.0, taper)
                self.b.exchange(db.drive_v)
        except BackendError:
            pass  # the DAQ halted its output at zero by itself
        raise CommissioningAborted(reason, fault, tuple(self.points))


def commission(
    backend: ShakerBackend,
    settings: CommissionSettings,
    calibration: SensorCalibration,
    ceiling: SafetyCeiling,
    stop_requested: Callable[[], str | None] = lambda: None,
    progress: Callable[[CommissionPoint], None] = lambda _p: None,
) -> CommissionResult:
    """Run the commissioning sweep on a started backend (left running at zero drive).

    ``stop_requested`` is polled every block (a reason string stops the sweep at zero
    drive: Ctrl-C in the verb); ``progress`` sees every point as it is measured.
    Raises ValueError before driving anything for a frequency the ceiling does not cover,
    CommissioningAborted on a fault, a DAQ error or a stop request.
    """
    targets = [min(settings.gamma_g, settings.ceiling_fraction * ceiling.gamma_max_g(f)) for f in settings.f_hz]
    measured = [(f, g) for f, g in zip(settings.f_hz, targets, strict=True) if f not in settings.skipped_f_hz()]
    run = _Sweep(backend, settings, calibration, ceiling, stop_requested)
    rest_blocks = max(2, math.ceil(settings.rest_s / backend.block_s)) + backend.latency_blocks
    rest = np.concatenate([run.block(0.0) for _ in range(rest_blocks)][backend.latency_blocks:], axis=1)
    problems = check_rest(rest, settings.rest)
    if problems:
        run.abort("the sensors at rest: " + "; ".join(problems), None)
    noise = tuple(float(x) for x in rest.std(axis=1))
    mean = tuple(float(x) for x in rest.mean(axis=1))
    run.f_hz = float(measured[0][0])
    run.ramp(settings.probe_drive_v, settings.ramp_s)
    run.hold(settings.settle_s)
    run.measure()
    for f, gamma_g in measured:
        target = min(settings.max_drive_v, gamma_g * run.vpg)
        run.f_hz = float(f)
        run.ramp(target, settings.ramp_s)
        run.hold(settings.settle_s)
        point = run.measure()
        run.points.append(point)
        progress(point)
    run.ramp(0.0, settings.ramp_s)
    for _ in range(backend.latency_blocks + 1):
        run.block(0.0)
    return CommissionResult(tuple(run.points), noise, mean)
