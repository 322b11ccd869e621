"""Phase-difference analysis of spinner pairs (paper Appendix B), ROS-free, numpy only.

Conventions (radians, seconds):
- phi = theta_2 - theta_1, unwrapped.
- The one-revolution trailing mean averages the last W samples, W = samples in one
  revolution (2 pi / |Omega| seconds); at the start of a record the window is
  whatever exists (sample k averages samples 0..k), as in the authors' ``*_smooth``
  series (which this reproduces to rounding from their ``*_raw`` series).
- Three-fold symmetry: phi and phi + 2 pi/3 are the same configuration, and the
  exchange of the two spinners maps phi to -phi, so :func:`fold_phase` maps a phase
  to its distance from the nearest multiple of 2 pi/3, in [0, pi/3]:
  0 = in-phase, pi/3 = anti-phase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SYMMETRY_PERIOD_RAD = 2.0 * math.pi / 3.0
ANTI_PHASE_RAD = math.pi / 3.0
MODES = ("in-phase", "anti-phase", "intermediate", "drift", "amplitude-death")
MODE_TOLERANCE_RAD = math.pi / 12.0
"""A locked pair is in-phase / anti-phase when its folded mean phase is this close to 0 / pi/3."""
DEATH_FRACTION = 0.1
"""A pair is stopped (amplitude death) below this fraction of its reference speed."""
EXPERIMENT_FRAME_RATE_HZ = 3.0
"""The paper's camera rate: the authors' recordings are sampled at it, and so are the model's analyses."""


def trailing_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over ``window`` samples along axis 0 (shorter window at the start).

    ``out[k] = mean(values[max(0, k - window + 1) : k + 1])``; NaN-free input assumed.
    """
    v = np.asarray(values, dtype=float)
    if isinstance(window, bool) or int(window) != window or window < 1:
        raise ValueError(f"window must be a positive integer number of samples, got {window!r}")
    window = int(window)
    if v.shape[0] == 0:
        return v.copy()
    c = np.concatenate([np.zeros((1, *v.shape[1:])), np.cumsum(v, axis=0)])
    k = np.arange(v.shape[0])
    lo = np.maximum(0, k - window + 1)
    count = (k + 1 - lo).reshape((-1,) + (1,) * (v.ndim - 1))
    return (c[k + 1] - c[lo]) / count


def revolution_window(t_s: np.ndarray, speed_rad_s: float) -> int:
    """Number of samples in one revolution at ``speed_rad_s`` for uniform samples ``t_s``.

    ``round(2 pi / |speed| / dt)``, at least 1, at most the record length.
    """
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("t_s must hold at least two sample times")
    dt = float(np.median(np.diff(t)))
    if not dt > 0.0:
        raise ValueError(f"t_s must increase, median step is {dt!r} s")
    speed = abs(float(speed_rad_s))
    if not math.isfinite(speed):
        raise ValueError(f"speed_rad_s must be finite, got {speed_rad_s!r}")
    if speed == 0.0:
        return t.size
    return int(min(t.size, max(1, round(2.0 * math.pi / speed / dt))))


def smooth_one_revolution(t_s: np.ndarray, values: np.ndarray, speed_rad_s: float) -> np.ndarray:
    """Trailing mean of ``values`` over one revolution at ``speed_rad_s``."""
    return trailing_mean(values, revolution_window(t_s, speed_rad_s))


def fold_phase(phi_rad: np.ndarray | float) -> np.ndarray | float:
    """Phase modulo the three-fold symmetry and the exchange phi -> -phi, in [0, pi/3]."""
    r = np.mod(phi_rad, SYMMETRY_PERIOD_RAD)
    out = np.minimum(r, SYMMETRY_PERIOD_RAD - r)
    return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class PhaseClass:
    """Outcome of one pair record.

    ``mode`` is one of :data:`MODES`; ``mean_phase_rad`` the smoothed phi at the end,
    folded into [0, pi/3] (NaN for drift); ``drift_rate_rad_s`` the fitted d phi/dt
    over the analysed tail (reported for every mode); ``mean_speed_rad_s`` the mean of
    the spinners' |speed| over the last revolution (or the tail for a stopped pair).
    """

    mode: str
    mean_phase_rad: float
    drift_rate_rad_s: float
    mean_speed_rad_s: float


def classify(
    t_s: np.ndarray,
    phi_rad: np.ndarray,
    speeds_rad_s: np.ndarray,
    *,
    reference_speed_rad_s: float | None = None,
    revolution_speed_rad_s: float | None = None,
    tail_fraction: float = 0.5,
    death_fraction: float = DEATH_FRACTION,
    mode_tolerance_rad: float = MODE_TOLERANCE_RAD,
    death_window_s: float | None = None,
) -> PhaseClass:
    """Classify a pair record into in-phase / anti-phase / intermediate / drift / amplitude death.

    ``t_s`` (T,), uniform; ``phi_rad`` (T,) unwrapped; ``speeds_rad_s`` (T,) or (T, N).
    Rules, in order:
    1. amplitude death: the mean |speed| over the last ``tail_fraction`` of the record
       is below ``death_fraction`` x ``reference_speed_rad_s`` (default: the mean
       |speed| over the record before the tail); with ``death_window_s`` set, the mean
       |speed| over the last ``death_window_s`` seconds instead, and the default
       reference is the largest mean |speed| over any window of that length (a pair
       that stops late, or early, in its record is still recognised);
    2. drift: the one-revolution smoothed phi changes by more than pi/3 over the tail
       (rate = least-squares slope of phi over the tail);
    3. otherwise locked; the folded smoothed phi at the end is in-phase within
       ``mode_tolerance_rad`` of 0, anti-phase within it of pi/3, else intermediate.
    The smoothing window is one revolution at ``revolution_speed_rad_s`` (default:
    the mean |speed| over the tail).
    """
    t = np.asarray(t_s, dtype=float)
    phi = np.asarray(phi_rad, dtype=float)
    sp = np.abs(np.asarray(speeds_rad_s, dtype=float))
    if sp.ndim == 1:
        sp = sp[:, None]
    if phi.shape != t.shape or sp.shape[0] != t.size:
        raise ValueError(f"t_s {t.shape}, phi_rad {phi.shape} and speeds_rad_s {sp.shape} lengths differ")
    if not 0.0 < tail_fraction <= 1.0:
        raise ValueError(f"tail_fraction must be in (0, 1], got {tail_fraction!r}")
    if t.size < 4:
        raise ValueError("a record needs at least 4 samples")
    tail = max(2, round(tail_fraction * t.size))
    tail_speed = float(np.mean(sp[-tail:]))
    ref = reference_speed_rad_s
    death_speed = tail_speed
    if death_window_s is not None:
        n_death = _death_samples(t, death_window_s)
        pair_speed = np.mean(sp, axis=1)
        death_speed = float(np.mean(pair_speed[-n_death:]))
        if ref is None:
            ref = float(np.max(trailing_mean(pair_speed, n_death)[n_death - 1 :]))
    elif ref is None:
        ref = float(np.mean(sp[: max(1, t.size - tail)]))
    ref = abs(float(ref))
    slope = float(np.polyfit(t[-tail:] - t[-tail], phi[-tail:], 1)[0])
    if ref > 0.0 and death_speed < death_fraction * ref:
        return PhaseClass("amplitude-death", float(fold_phase(phi[-1])), slope, death_speed)
    window = revolution_window(t, tail_speed if revolution_speed_rad_s is None else revolution_speed_rad_s)
    smooth = trailing_mean(phi, window)
    last_rev_speed = float(np.mean(sp[-window:]))
    if abs(smooth[-1] - smooth[-tail]) > ANTI_PHASE_RAD:
        return PhaseClass("drift", math.nan, slope, last_rev_speed)
    mean_phase = float(fold_phase(smooth[-1]))
    return PhaseClass(locked_mode(mean_phase, mode_tolerance_rad), mean_phase, slope, last_rev_speed)


def locked_mode(mean_phase_rad: float, tolerance_rad: float = MODE_TOLERANCE_RAD) -> str:
    """The mode of a locked pair from its folded mean phase (rad, in [0, pi/3]).

    'in-phase' within ``tolerance_rad`` of 0, 'anti-phase' within it of pi/3, else 'intermediate'.
    """
    if mean_phase_rad <= tolerance_rad:
        return "in-phase"
    return "anti-phase" if mean_phase_rad >= ANTI_PHASE_RAD - tolerance_rad else "intermediate"


def _death_samples(t_s: np.ndarray, death_window_s: float) -> int:
    """Samples in the last ``death_window_s`` seconds (at least 2, at most the record)."""
    window_s = float(death_window_s)
    if not (math.isfinite(window_s) and window_s > 0.0):
        raise ValueError(f"death_window_s must be a positive number of seconds, got {death_window_s!r}")
    dt = float(np.median(np.diff(t_s)))
    return int(min(t_s.size, max(2, round(window_s / dt))))


@dataclass(frozen=True)
class BistableSplit:
    """Two-group split of mean phases at one spacing (paper: bistable if means differ > pi/12)."""

    bistable: bool
    low_mean_rad: float
    high_mean_rad: float
    low_members: tuple[int, ...]
    high_members: tuple[int, ...]


def split_bistable(mean_phases_rad: np.ndarray, threshold_rad: float = math.pi / 12.0) -> BistableSplit:
    """Optimal 2-cluster split of values on a line (least within-group squares).

    Bistable when the two group means differ by more than ``threshold_rad``; with a
    single value both groups are that value.
    """
    v = np.asarray(mean_phases_rad, dtype=float).ravel()
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError("mean_phases_rad must be a non-empty array of finite values")
    order = np.argsort(v, kind="stable")
    s = v[order]
    if s.size == 1:
        return BistableSplit(False, float(s[0]), float(s[0]), (int(order[0]),), ())
    best_k, best_cost = 1, math.inf
    for k in range(1, s.size):
        cost = float(np.sum((s[:k] - s[:k].mean()) ** 2) + np.sum((s[k:] - s[k:].mean()) ** 2))
        if cost < best_cost - 1e-15:
            best_k, best_cost = k, cost
    lo, hi = s[:best_k].mean(), s[best_k:].mean()
    return BistableSplit(
        bool(hi - lo > threshold_rad),
        float(lo),
        float(hi),
        tuple(int(i) for i in sorted(order[:best_k])),
        tuple(int(i) for i in sorted(order[best_k:])),
    )
