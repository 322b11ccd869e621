"""Phase analysis of spinner-pair records, ROS-free (the maths; files are written by :mod:`.outputs`).

A :class:`PairSeries` is one record of a pair (a session, a table or one trial of the
authors' data) on a uniform time axis; :func:`analyze_pair` applies the conventions of
:mod:`spinner_common.phase` (phi = theta_2 - theta_1, one-revolution trailing mean,
folding into [0, pi/3], classification); :func:`tracking_error` compares tracked
angles with ground truth. Units: seconds, radians, rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from spinner_common.phase import (
    DEATH_FRACTION,
    SYMMETRY_PERIOD_RAD,
    BistableSplit,
    PhaseClass,
    classify,
    revolution_window,
    split_bistable,
    trailing_mean,
)

if TYPE_CHECKING:
    from .network import NetworkResult

NOMINAL_FREE_SPEED_RAD_S = 0.19  # paper: isolated spinner at 90 Hz, 1.6 g
DEATH_WINDOW_S = 5.0  # a pair is stopped when its mean speed over the last 5 s (15 frames at 3 fps) is low


@dataclass
class PairSeries:
    """One record of a spinner pair, uniformly sampled.

    ``phi_rad`` (T,) = theta_2 - theta_1, unwrapped; ``theta_rad`` (T, 2) when the
    angles are known; ``omega_rad_s`` (T, 2) per-spinner speeds or (T, 1) the pair's
    mean |speed| (None when unknown). ``free_speed_rad_s``: the spinners' free speed
    if known (sets the smoothing window of a stopped pair).
    """

    label: str
    t_s: np.ndarray
    phi_rad: np.ndarray
    theta_rad: np.ndarray | None = None
    omega_rad_s: np.ndarray | None = None
    free_speed_rad_s: float | None = None
    spinner_ids: tuple[int, int] = (1, 2)
    designs: tuple[str, str] = ("", "")
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.t_s = np.asarray(self.t_s, dtype=float)
        self.phi_rad = np.asarray(self.phi_rad, dtype=float)
        n = self.t_s.size
        if self.t_s.ndim != 1 or self.phi_rad.shape != (n,):
            raise ValueError(f"{self.label}: t_s {self.t_s.shape} and phi_rad {self.phi_rad.shape} must be (T,)")
        if n < 4:
            raise ValueError(f"{self.label}: {n} samples; a record needs at least 4")
        for name in ("theta_rad", "omega_rad_s"):
            value = getattr(self, name)
            if value is not None:
                value = np.asarray(value, dtype=float)
                if value.ndim != 2 or value.shape[0] != n:
                    raise ValueError(f"{self.label}: {name} has shape {value.shape}, expected ({n}, 2)")
                setattr(self, name, value)
        if not np.all(np.isfinite(self.phi_rad)) or not np.all(np.isfinite(self.t_s)):
            raise ValueError(f"{self.label}: t_s and phi_rad must be finite")
        if not np.all(np.diff(self.t_s) > 0):
            raise ValueError(f"{self.label}: t_s must increase strictly")

    @property
    def dt_s(self) -> float:
        return float(np.median(np.diff(self.t_s)))


@dataclass(frozen=True)
class PairResult:
    """The analysis of one :class:`PairSeries`.

    ``window_samples``: the one-revolution trailing-mean window; ``revolution_speed_rad_s``
    the speed it stands for; ``mean_speed_rad_s`` NaN when the record has no speeds;
    ``free_speed_rad_s`` the spinners' free speed from the run description (None: unknown).
    """

    label: str
    mode: str
    mean_phase_rad: float
    drift_rate_rad_s: float
    mean_speed_rad_s: float
    window_samples: int
    revolution_speed_rad_s: float
    n_samples: int
    duration_s: float
    phi_smooth_rad: np.ndarray
    free_speed_rad_s: float | None = None

    def summary(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "mode": self.mode,
            "mean_phase_rad": _num(self.mean_phase_rad),
            "drift_rate_rad_s": _num(self.drift_rate_rad_s),
            "mean_speed_rad_s": _num(self.mean_speed_rad_s),
            "window_samples": self.window_samples,
            "revolution_speed_rad_s": _num(self.revolution_speed_rad_s),
            "n_samples": self.n_samples,
            "duration_s": _num(self.duration_s),
            "free_speed_rad_s": None if self.free_speed_rad_s is None else _num(self.free_speed_rad_s),
        }


def _num(x: float) -> float | None:
    """A float for YAML (None for NaN)."""
    return None if not math.isfinite(x) else float(x)


def revolution_speed(series: PairSeries) -> float:
    """Speed whose revolution sets the smoothing window.

    The mean |speed| over the second half of the record; for a record without speeds,
    or a pair stopped there (below DEATH_FRACTION of its free speed), the free speed
    (default NOMINAL_FREE_SPEED_RAD_S).
    """
    free = abs(series.free_speed_rad_s) if series.free_speed_rad_s else NOMINAL_FREE_SPEED_RAD_S
    if series.omega_rad_s is None:
        return free
    half = series.omega_rad_s[series.t_s.size // 2:]
    measured = float(np.mean(np.abs(half)))
    return measured if measured >= DEATH_FRACTION * free else free


def analyze_pair(series: PairSeries, window_samples: int | None = None) -> PairResult:
    """Smooth and classify one record (window: one revolution, or ``window_samples``)."""
    t = series.t_s
    if window_samples is None:
        speed = revolution_speed(series)
        window = revolution_window(t, speed)
    else:
        window = int(window_samples)
        if window < 1:
            raise ValueError(f"window_samples must be >= 1, got {window_samples!r}")
        speed = 2.0 * math.pi / (window * series.dt_s)
    has_speeds = series.omega_rad_s is not None
    speeds = series.omega_rad_s if has_speeds else np.full((t.size, 1), speed)
    cls: PhaseClass = classify(
        t, series.phi_rad, speeds,
        reference_speed_rad_s=None if has_speeds else speed,
        revolution_speed_rad_s=2.0 * math.pi / (window * series.dt_s),
        death_window_s=DEATH_WINDOW_S,
    )
    return PairResult(
        label=series.label,
        mode=cls.mode,
        mean_phase_rad=cls.mean_phase_rad,
        drift_rate_rad_s=cls.drift_rate_rad_s,
        mean_speed_rad_s=cls.mean_speed_rad_s if has_speeds else math.nan,
        window_samples=window,
        revolution_speed_rad_s=speed,
        n_samples=t.size,
        duration_s=float(t[-1] - t[0]),
        phi_smooth_rad=trailing_mean(series.phi_rad, window),
        free_speed_rad_s=series.free_speed_rad_s,
    )


@dataclass(frozen=True)
class TrackingError:
    """Tracker angle minus ground truth, per spinner, at identical stamps.

    The constant offset between the tracker's and the model's angle origins (taken
    modulo the 2 pi/3 symmetry) is removed; ``error_rad`` (K, 2) is then wrapped into
    [-pi/3, pi/3); ``branch_slips`` counts samples whose unwrapped error is a whole
    symmetry period (2 pi/3) or more away, i.e. lost or gained thirds of a turn.
    ``phase_bias_rad`` and ``phase_rms_rad`` are those of phi = theta_2 - theta_1 with no
    offset removed: the tracked minus the true phase difference, its (circular, modulo
    2 pi/3) mean, signed, and the RMS of its error.
    """

    t_s: np.ndarray
    error_rad: np.ndarray
    offset_rad: tuple[float, float]
    rms_rad: tuple[float, float]
    max_abs_rad: tuple[float, float]
    branch_slips: tuple[int, int]
    phase_bias_rad: float
    phase_rms_rad: float

    def summary(self) -> dict[str, Any]:
        return {
            "paired_samples": int(self.t_s.size),
            "offset_rad": [float(x) for x in self.offset_rad],
            "rms_rad": [float(x) for x in self.rms_rad],
            "max_abs_rad": [float(x) for x in self.max_abs_rad],
            "branch_slips": [int(x) for x in self.branch_slips],
            "phase_bias_rad": float(self.phase_bias_rad),
            "phase_rms_rad": float(self.phase_rms_rad),
        }


def tracking_error(t_s: np.ndarray, theta_rad: np.ndarray, truth_rad: np.ndarray) -> TrackingError:
    """Compare tracked angles (K, 2) with ground truth (K, 2) sampled at the same instants."""
    d = np.asarray(theta_rad, dtype=float) - np.asarray(truth_rad, dtype=float)
    if d.ndim != 2 or d.shape[0] == 0:
        raise ValueError(f"tracking_error: need (K, 2) angle arrays with K > 0, got {d.shape}")
    p = SYMMETRY_PERIOD_RAD
    offset = _circular_mean(d, p)
    centred = d - offset
    k = np.round(centred / p)
    err = centred - k * p
    dphi = d[:, 1] - d[:, 0]
    phase_bias = float(_circular_mean(dphi, p))
    phase_err = phase_bias + np.remainder(dphi - phase_bias + 0.5 * p, p) - 0.5 * p
    return TrackingError(
        t_s=np.asarray(t_s, dtype=float),
        error_rad=err,
        offset_rad=tuple(float(x) for x in offset),
        rms_rad=tuple(float(x) for x in np.sqrt(np.mean(err**2, axis=0))),
        max_abs_rad=tuple(float(x) for x in np.max(np.abs(err), axis=0)),
        branch_slips=tuple(int(x) for x in np.sum(k != np.median(k, axis=0), axis=0)),
        phase_bias_rad=phase_bias,
        phase_rms_rad=float(np.sqrt(np.mean(phase_err**2))),
    )


def _circular_mean(x: np.ndarray, period: float) -> np.ndarray:
    """Mean of angles ``x`` (along axis 0) known modulo ``period``, in [-period/2, period/2]."""
    return np.angle(np.mean(np.exp(1j * x * (2.0 * math.pi / period)), axis=0)) * (period / (2.0 * math.pi))


@dataclass(frozen=True)
class AnalysisResult:
    """What :func:`spinner_lab.analysis.analyze.analyze_session` found and wrote.

    ``pairs``: one result per record (one for a session or a simulated trajectory, one
    per trial of the authors' data); ``bistable``: the two-group split of their mean
    phases when there are several records; ``truth``/``tracking``: the ground-truth
    pair and the tracker-vs-truth error of a simulated session; ``network``: every pair of a
    session's spinners and their order parameter (summary keys ``spinner_pairs``, ``order_parameter``).
    """

    source: str
    kind: str
    pairs: tuple[PairResult, ...]
    bistable: BistableSplit | None = None
    truth: PairResult | None = None
    tracking: TrackingError | None = None
    files: tuple[Path, ...] = ()
    warnings: tuple[str, ...] = ()
    network: NetworkResult | None = None

    @property
    def mode(self) -> str:
        """The mode of a single record; 'bistable' / the common mode for several."""
        if len(self.pairs) == 1:
            return self.pairs[0].mode
        if self.bistable is not None and self.bistable.bistable:
            return "bistable"
        modes = {p.mode for p in self.pairs}
        return modes.pop() if len(modes) == 1 else "mixed"

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"source": self.source, "kind": self.kind, "mode": self.mode}
        if self.bistable is not None:
            b = self.bistable
            out["bistable"] = {
                "bistable": b.bistable, "low_mean_rad": b.low_mean_rad, "high_mean_rad": b.high_mean_rad,
                "low_members": list(b.low_members), "high_members": list(b.high_members),
            }
        out["pairs"] = [p.summary() for p in self.pairs]
        if self.truth is not None:
            out["ground_truth"] = self.truth.summary()
        if self.tracking is not None:
            out["tracking_error"] = self.tracking.summary()
        if self.network is not None:
            out.update(self.network.summary())
        out["files"] = [p.name for p in self.files]
        out["warnings"] = list(self.warnings)
        return out


def bistable_split(results: list[PairResult]) -> BistableSplit | None:
    """Two-group split of the locked records' mean phases (None for fewer than two)."""
    phases = [r.mean_phase_rad for r in results if math.isfinite(r.mean_phase_rad)]
    return split_bistable(np.array(phases)) if len(phases) >= 2 else None
