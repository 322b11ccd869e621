"""Least-squares amplitude estimation over an integer number of drive cycles.

Conventions: accelerations in g (peak amplitude, not RMS); phases in radians,
measured against the drive's own phase accumulator, so a channel whose signal is
``A cos(2 pi phi + phase)`` (phi = drive phase in cycles) reports ``phase``.
The fit model per channel is DC + harmonics 1..5 of the drive + an f/2 term
(Faraday-onset indicator) + a linear amplitude slope of the fundamental (so a
ramping amplitude is reported at the window's centre, not smeared into other
terms) + optionally a mains-pickup term when it is separable from all of those.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

N_HARMONICS = 5


def window_cycles(f_hz: float, min_window_s: float = 0.1) -> int:
    """Smallest even number of drive cycles lasting at least ``min_window_s`` (even: whole f/2 cycles)."""
    if not f_hz > 0:
        raise ValueError(f"f_hz must be > 0, got {f_hz!r}")
    return max(2, 2 * math.ceil(min_window_s * f_hz / 2.0 - 1e-9))


def window_samples(sample_rate_hz: float, f_hz: float, min_window_s: float = 0.1) -> int:
    """Number of samples spanning :func:`window_cycles` cycles (rounded to the nearest sample)."""
    return round(window_cycles(f_hz, min_window_s) * sample_rate_hz / f_hz)


@dataclass(frozen=True)
class SensorCalibration:
    """Per-sensor calibration: volts per g and sign (+1 or -1, -1 for a sensor mounted inverted)."""

    sensitivity_v_per_g: tuple[float, float] = (0.1, 0.1)
    sign: tuple[int, int] = (1, 1)

    def __post_init__(self) -> None:
        for i, s in enumerate(self.sensitivity_v_per_g):
            if not s > 0:
                raise ValueError(f"sensitivity_v_per_g[{i}] must be > 0, got {s!r}")
        for i, s in enumerate(self.sign):
            if s not in (1, -1):
                raise ValueError(f"sign[{i}] must be +1 or -1, got {s!r}")

    def to_g(self, samples_v: np.ndarray) -> np.ndarray:
        """Convert a (2, n) block of volts to calibrated g."""
        scale = np.asarray(self.sign, float) / np.asarray(self.sensitivity_v_per_g, float)
        return samples_v * scale[:, None]


@dataclass(frozen=True)
class ChannelFit:
    """Fit result for one channel. ``harmonics_g[m-1]`` is the peak amplitude of harmonic m."""

    gamma_g: float
    phase_rad: float
    phasor_g: complex
    harmonics_g: tuple[float, ...]
    subharmonic_g: float
    dc_g: float
    thd: float
    snr_db: float
    peak_g: float

    @property
    def subharmonic_ratio(self) -> float:
        """f/2 amplitude relative to the fundamental (Faraday-onset indicator)."""
        return self.subharmonic_g / self.gamma_g if self.gamma_g > 0 else math.inf


def _design(phase_cycles: np.ndarray, t_s: np.ndarray | None, mains_hz: float | None) -> np.ndarray:
    cols = [np.ones_like(phase_cycles)]
    for m in range(1, N_HARMONICS + 1):
        w = 2.0 * np.pi * m * phase_cycles
        cols += [np.cos(w), np.sin(w)]
    w = np.pi * phase_cycles
    cols += [np.cos(w), np.sin(w)]
    # amplitude slope of the fundamental (ramps): tau in [-1/2, 1/2] across the window, so the
    # fundamental's coefficients give its amplitude at the window's centre
    tau = np.linspace(-0.5, 0.5, phase_cycles.size)
    w = 2.0 * np.pi * phase_cycles
    cols += [tau * np.cos(w), tau * np.sin(w)]
    if mains_hz is not None and t_s is not None:
        w = 2.0 * np.pi * mains_hz * t_s
        cols += [np.cos(w), np.sin(w)]
    return np.stack(cols, axis=1)


def mains_separable(f_hz: float, window_s: float, mains_hz: float | None) -> bool:
    """True if the mains line is at least one resolution bin (1/window) from DC, f/2 and harmonics 1..5."""
    if mains_hz is None:
        return False
    freqs = [0.0, 0.5 * f_hz] + [m * f_hz for m in range(1, N_HARMONICS + 1)]
    return min(abs(mains_hz - x) for x in freqs) >= 1.0 / window_s


def fit_harmonics(
    samples_g: np.ndarray,
    phase_cycles: np.ndarray,
    t_s: np.ndarray | None = None,
    mains_hz: float | None = None,
    peak_tail: int | None = None,
) -> list[ChannelFit]:
    """Fit each row of ``samples_g`` (channels x n) against the drive phase ``phase_cycles`` (n,).

    ``phase_cycles`` must be unwrapped modulo 2 cycles at most (the f/2 term needs
    it continuous). ``t_s`` (n,) and ``mains_hz`` add a mains term. The time-domain
    peak |x - DC| is taken over the last ``peak_tail`` samples (default: all).
    """
    x = np.atleast_2d(np.asarray(samples_g, float))
    n = x.shape[1]
    if phase_cycles.shape != (n,):
        raise ValueError(f"phase_cycles must have shape ({n},), got {phase_cycles.shape}")
    a = _design(phase_cycles, t_s, mains_hz)
    if n <= a.shape[1]:
        raise ValueError(f"window of {n} samples too short for {a.shape[1]} fit terms")
    # Normal equations: the basis is close to orthogonal over whole cycles, so this is well
    # conditioned, and far cheaper than an SVD-based lstsq at 20 updates per second.
    # A window whose drive phase does not advance (no drive yet) makes them singular: it has no
    # harmonics to fit, only its DC level (column 0).
    try:
        coef = np.linalg.solve(a.T @ a, a.T @ x.T)
    except np.linalg.LinAlgError:
        coef = np.zeros((a.shape[1], x.shape[0]))
        coef[0] = x.mean(axis=1)
    resid = x.T - a @ coef
    dof = n - a.shape[1]
    tail = n if peak_tail is None else max(1, min(n, peak_tail))
    out = []
    for c in range(x.shape[0]):
        k = coef[:, c]
        # A cos(2 pi phi + p) = A cos p cos - A sin p sin  ->  phasor = a_cos - 1j a_sin
        phasors = [complex(k[2 * m - 1], -k[2 * m]) for m in range(1, N_HARMONICS + 1)]
        amps = tuple(abs(p) for p in phasors)
        sub = abs(complex(k[2 * N_HARMONICS + 1], -k[2 * N_HARMONICS + 2]))
        noise_var = float(resid[:, c] @ resid[:, c]) / dof
        sig_pow = amps[0] ** 2 / 2.0
        snr_db = -math.inf if sig_pow <= 0 else 10.0 * math.log10(sig_pow / noise_var) if noise_var > 0 else math.inf
        thd = math.sqrt(sum(h * h for h in amps[1:])) / amps[0] if amps[0] > 0 else math.inf
        peak = float(np.max(np.abs(x[c, n - tail:] - k[0])))
        out.append(
            ChannelFit(
                gamma_g=amps[0], phase_rad=math.atan2(phasors[0].imag, phasors[0].real), phasor_g=phasors[0],
                harmonics_g=amps, subharmonic_g=sub, dc_g=float(k[0]), thd=thd, snr_db=snr_db, peak_g=peak,
            )
        )
    return out


@dataclass(frozen=True)
class CombinedEstimate:
    """Both sensors combined: the controlled value is |(p1 + p2) / 2| (fundamental phasors)."""

    channels: tuple[ChannelFit, ChannelFit]
    gamma_g: float
    rocking: float
    phase_diff_rad: float

    @property
    def subharmonic_ratio(self) -> float:
        """Largest f/2 ratio of the two channels."""
        return max(c.subharmonic_ratio for c in self.channels)


def combine(fits: list[ChannelFit]) -> CombinedEstimate:
    """Phasor mean of two calibrated channels, rocking |p1 - p2| / |p1 + p2| and phase difference."""
    if len(fits) != 2:
        raise ValueError(f"combine needs exactly 2 channel fits, got {len(fits)}")
    p1, p2 = fits[0].phasor_g, fits[1].phasor_g
    s = p1 + p2
    rocking = abs(p1 - p2) / abs(s) if abs(s) > 0 else math.inf
    dphi = math.atan2((p1 * p2.conjugate()).imag, (p1 * p2.conjugate()).real) if abs(p1 * p2) > 0 else 0.0
    return CombinedEstimate(channels=(fits[0], fits[1]), gamma_g=abs(s) / 2.0, rocking=rocking, phase_diff_rad=dphi)


def fast_amplitude_g(samples_g: np.ndarray) -> np.ndarray:
    """Quick per-channel amplitude sqrt(2) x AC RMS of a short (2, n) segment, for fault checks."""
    x = samples_g - samples_g.mean(axis=1, keepdims=True)
    return np.sqrt(2.0 * np.mean(x * x, axis=1))
