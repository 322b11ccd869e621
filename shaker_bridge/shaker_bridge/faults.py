"""Fault and warning detection. Each check is a pure function of one update's data.

Faults (drive to zero fast, state FAULT latched until reset) and warnings (reported,
no action). Accelerations in g, drive in V, ratios as fractions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from shaker_bridge.estimator import CombinedEstimate


class FaultCode(StrEnum):
    """Why the drive was cut. NONE while no fault is latched."""

    NONE = "NONE"
    ACCEL_LOSS = "ACCEL_LOSS"
    ACCEL_OPEN = "ACCEL_OPEN"
    ADC_CLIP = "ADC_CLIP"
    OPEN_LOOP = "OPEN_LOOP"
    SENSOR_DISAGREE = "SENSOR_DISAGREE"
    SENSOR_POLARITY = "SENSOR_POLARITY"
    CEILING = "CEILING"
    FARADAY = "FARADAY"
    HEARTBEAT_LOST = "HEARTBEAT_LOST"
    DAQ_ERROR = "DAQ_ERROR"
    DAQ_STALL = "DAQ_STALL"
    ABORT = "ABORT"


class Warn(StrEnum):
    """Conditions reported without cutting the drive."""

    DRIVE_SATURATION = "DRIVE_SATURATION"
    SENSOR_DISAGREE = "SENSOR_DISAGREE"
    FARADAY_ONSET = "FARADAY_ONSET"
    LOW_SNR = "LOW_SNR"
    LOST_HOLD = "LOST_HOLD"


@dataclass(frozen=True)
class Fault:
    """A detected fault: code, human-readable reason, sample-clock time (s)."""

    code: FaultCode
    reason: str
    t_s: float


@dataclass(frozen=True)
class FaultLimits:
    """Detection thresholds.

    accel_loss_ratio: a channel below this x the drive's prediction is lost.
    min_predicted_g: loss/open-loop checks only above this predicted amplitude.
    clip_fraction: samples at or beyond this x full scale count as clipped.
    open_loop_ratio: measured drive-per-g above this x the map is open loop.
    disagree_warn / disagree_fault: rocking |p1-p2|/|p1+p2| limits.
    phase_fault_deg: channel phase difference limit; polarity_deg and beyond means swapped sign.
    faraday_warn_ratio / faraday_fault_ratio: f/2 amplitude / fundamental, judged only when the
        f/2 amplitude exceeds faraday_min_g (mains pickup near f/2 stays below it); the fault
        needs faraday_updates consecutive updates over the limit (Faraday waves grow over
        seconds; a one-window transient of the suspension mode does not count).
    min_snr_db: below this the estimate is invalid (integrator frozen).
    heartbeat_timeout_s: None disables the command-heartbeat watchdog.
    """

    accel_loss_ratio: float = 0.3
    min_predicted_g: float = 0.05
    clip_fraction: float = 0.999
    open_loop_ratio: float = 2.0
    disagree_warn: float = 0.005
    disagree_fault: float = 0.01
    phase_fault_deg: float = 5.0
    polarity_deg: float = 150.0
    faraday_warn_ratio: float = 0.01
    faraday_fault_ratio: float = 0.05
    faraday_min_g: float = 0.005
    faraday_updates: int = 5
    min_snr_db: float = 20.0
    heartbeat_timeout_s: float | None = None


def check_open_channel(flags: tuple[bool, bool] | None, t_s: float) -> Fault | None:
    """The DAQ's open-channel detection flagged a sensor."""
    if flags and any(flags):
        chans = [i for i, f in enumerate(flags) if f]
        return Fault(FaultCode.ACCEL_OPEN, f"open accelerometer channel(s) {chans} (DAQ open-channel detection)", t_s)
    return None


def check_clipping(
    samples_v: np.ndarray, ai_range_v: tuple[float, float], limits: FaultLimits, t_s: float
) -> Fault | None:
    """Any input sample at the ADC's full scale."""
    for c in range(samples_v.shape[0]):
        n = int(np.count_nonzero(np.abs(samples_v[c]) >= limits.clip_fraction * ai_range_v[c]))
        if n:
            reason = f"ADC clipping on channel {c}: {n} samples at +/-{ai_range_v[c]:.4g} V"
            return Fault(FaultCode.ADC_CLIP, reason, t_s)
    return None


def check_ceiling(peak_g: np.ndarray, trip_g: float, t_s: float) -> Fault | None:
    """Time-domain peak of either calibrated sensor beyond the ceiling's trip level."""
    worst = int(np.argmax(peak_g))
    if peak_g[worst] > trip_g:
        return Fault(FaultCode.CEILING, f"peak {peak_g[worst]:.4g} g on channel {worst} above trip {trip_g:.4g} g", t_s)
    return None


def check_accel_loss(fast_g: np.ndarray, predicted_g: float, limits: FaultLimits, t_s: float) -> Fault | None:
    """Channels far below what the drive predicts: one -> ACCEL_LOSS, both -> OPEN_LOOP."""
    if not predicted_g > limits.min_predicted_g:
        return None
    low = [c for c in range(len(fast_g)) if fast_g[c] < limits.accel_loss_ratio * predicted_g]
    if len(low) == len(fast_g):
        return Fault(
            FaultCode.OPEN_LOOP,
            f"both accelerometers ({fast_g[0]:.3g}, {fast_g[1]:.3g} g) far below the drive's prediction "
            f"{predicted_g:.3g} g: drive not reaching the platform?",
            t_s,
        )
    if low:
        c = low[0]
        return Fault(
            FaultCode.ACCEL_LOSS,
            f"accelerometer {c} reads {fast_g[c]:.3g} g, far below the predicted {predicted_g:.3g} g (sensor lost)",
            t_s,
        )
    return None


def check_open_loop(drive_per_g_ratio: float, limits: FaultLimits, t_s: float) -> Fault | None:
    """Measured drive per g far above the commissioning map."""
    if drive_per_g_ratio > limits.open_loop_ratio:
        return Fault(
            FaultCode.OPEN_LOOP,
            f"drive per g is {drive_per_g_ratio:.3g} x the map (limit {limits.open_loop_ratio:.3g}): open loop",
            t_s,
        )
    return None


def check_channel_balance(est: CombinedEstimate, limits: FaultLimits, t_s: float) -> Fault | None:
    """One channel's fitted fundamental far below the other's: that sensor is lost."""
    g = [c.gamma_g for c in est.channels]
    lo = int(np.argmin(g))
    if g[lo] < limits.accel_loss_ratio * g[1 - lo]:
        return Fault(FaultCode.ACCEL_LOSS, f"accelerometer {lo} reads {g[lo]:.3g} g against {g[1 - lo]:.3g} g", t_s)
    return None


def check_disagreement(est: CombinedEstimate, limits: FaultLimits, t_s: float) -> tuple[Fault | None, list[Warn]]:
    """Sensor disagreement: rocking and phase difference; ~180 deg means swapped polarity."""
    dphi_deg = abs(math.degrees(est.phase_diff_rad))
    if dphi_deg >= limits.polarity_deg:
        return Fault(FaultCode.SENSOR_POLARITY, f"sensors {dphi_deg:.1f} deg apart: swapped polarity?", t_s), []
    if dphi_deg > limits.phase_fault_deg:
        return Fault(FaultCode.SENSOR_DISAGREE, f"sensor phase difference {dphi_deg:.2f} deg", t_s), []
    if est.rocking > limits.disagree_fault:
        return Fault(FaultCode.SENSOR_DISAGREE, f"sensor disagreement {100 * est.rocking:.3g} %", t_s), []
    return None, ([Warn.SENSOR_DISAGREE] if est.rocking > limits.disagree_warn else [])


def check_faraday(est: CombinedEstimate, limits: FaultLimits, t_s: float) -> tuple[Fault | None, list[Warn]]:
    """f/2 component relative to the fundamental: Faraday waves forming."""
    r = est.subharmonic_ratio
    if max(c.subharmonic_g for c in est.channels) <= limits.faraday_min_g:
        return None, []
    if r > limits.faraday_fault_ratio:
        return Fault(FaultCode.FARADAY, f"f/2 component {100 * r:.3g} % of the fundamental: Faraday waves", t_s), [
            Warn.FARADAY_ONSET
        ]
    return None, ([Warn.FARADAY_ONSET] if r > limits.faraday_warn_ratio else [])
