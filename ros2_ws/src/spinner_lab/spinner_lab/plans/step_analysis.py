"""A step's samples -> whether the pair has settled, and the step's result (ROS-free).

Samples are the pair's measured states: run time t (s), unwrapped angles theta_1, theta_2
(rad) and speeds omega_1, omega_2 (rad/s). phi = theta_2 - theta_1. A revolution is one turn
at the pair's mean measured |speed| over the samples analysed. Phase conventions, the modes
and the folding into [0, pi/3] are those of :mod:`spinner_common.phase`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from spinner_common.phase import DEATH_FRACTION, classify, fold_phase, revolution_window, trailing_mean


@dataclass(frozen=True)
class PairSamples:
    """Uniformly sampled pair states: t_s (T,), theta_rad (T, 2), omega_rad_s (T, 2)."""

    t_s: np.ndarray
    theta_rad: np.ndarray
    omega_rad_s: np.ndarray

    @property
    def phi_rad(self) -> np.ndarray:
        """theta_2 - theta_1, rad (T,)."""
        return self.theta_rad[:, 1] - self.theta_rad[:, 0]

    def since(self, t0_s: float) -> PairSamples:
        """The samples at t >= t0_s."""
        keep = self.t_s >= t0_s
        return PairSamples(self.t_s[keep], self.theta_rad[keep], self.omega_rad_s[keep])

    def first_until(self, t1_s: float) -> PairSamples:
        """The samples at t <= t1_s."""
        keep = self.t_s <= t1_s
        return PairSamples(self.t_s[keep], self.theta_rad[keep], self.omega_rad_s[keep])

    def mean_speed_rad_s(self) -> float:
        """Mean |speed| of both spinners, rad/s (0 without samples)."""
        return float(np.mean(np.abs(self.omega_rad_s))) if self.t_s.size else 0.0

    def first_revolutions(self, n: float, min_samples: int = 4) -> PairSamples:
        """The samples up to (and including) the one where ``n`` revolutions are complete (at least ``min_samples``)."""
        if self.t_s.size < 2:
            return self
        speed = np.mean(np.abs(self.omega_rad_s), axis=1)
        turned = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(self.t_s))]) / (2 * math.pi)
        end = max(min_samples, int(np.searchsorted(turned, n)) + 1)
        return PairSamples(self.t_s[:end], self.theta_rad[:end], self.omega_rad_s[:end])

    def revolutions(self) -> float:
        """Revolutions turned: integral of the pair's mean |speed| over time / 2 pi."""
        if self.t_s.size < 2:
            return 0.0
        speed = np.mean(np.abs(self.omega_rad_s), axis=1)
        return float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(self.t_s)) / (2.0 * math.pi))


def one_revolution_mean(samples: PairSamples) -> np.ndarray:
    """The trailing one-revolution mean of phi (T,), unfolded, rad."""
    return trailing_mean(samples.phi_rad, revolution_window(samples.t_s, samples.mean_speed_rad_s()))


def current_phase_rad(samples: PairSamples) -> float:
    """The latest one-revolution mean phase, folded into [0, pi/3], rad (NaN with fewer than 2 samples)."""
    return float(fold_phase(float(one_revolution_mean(samples)[-1]))) if samples.t_s.size >= 2 else math.nan


def settled(samples: PairSamples, tolerance_rad: float, reference_speed_rad_s: float) -> bool:
    """Whether the one-revolution mean phase varied less than ``tolerance_rad`` over the last revolution.

    Needs two revolutions of samples (one to form the mean, one to watch it). A stopped pair
    (mean |speed| below the death fraction of ``reference_speed_rad_s``) counts as settled.
    """
    if samples.t_s.size < 4:
        return False
    revolution_s = 2.0 * math.pi / reference_speed_rad_s
    if samples.t_s[-1] - samples.t_s[0] >= revolution_s:
        if samples.since(samples.t_s[-1] - revolution_s).mean_speed_rad_s() < DEATH_FRACTION * reference_speed_rad_s:
            return True
    if samples.revolutions() < 2.0:
        return False
    smooth = one_revolution_mean(samples)
    window = revolution_window(samples.t_s, samples.mean_speed_rad_s())
    last = smooth[-window:]
    return float(np.max(last) - np.min(last)) < tolerance_rad


def speeds_settled(samples: PairSamples, window_s: float, tolerance: float) -> bool:
    """Whether each spinner's mean |speed| over the last ``window_s`` differs from its mean over the window
    before by less than ``tolerance`` (relative to the larger of the two); needs two windows of samples."""
    if samples.t_s.size < 4 or samples.t_s[-1] - samples.t_s[0] < 2.0 * window_s:
        return False
    t_end = samples.t_s[-1]
    last = np.abs(samples.omega_rad_s[samples.t_s > t_end - window_s])
    before = np.abs(samples.omega_rad_s[(samples.t_s > t_end - 2 * window_s) & (samples.t_s <= t_end - window_s)])
    if last.shape[0] < 2 or before.shape[0] < 2:
        return False
    a, b = last.mean(axis=0), before.mean(axis=0)
    scale = np.maximum(np.maximum(a, b), 1e-12)
    return bool(np.all(np.abs(a - b) / scale < tolerance))


@dataclass(frozen=True)
class StepResult:
    """One step's result over its hold (angles in rad, speeds rad/s, times run-time s).

    ``mean_phase_rad``: the hold's mean phi, folded into [0, pi/3] (NaN for drift);
    ``std_phase_rad``: standard deviation of phi over the hold; ``final_phase_rad``: the
    one-revolution mean at the end of the hold, folded; ``mode`` and ``drift_rate_rad_s``:
    :func:`spinner_common.phase.classify`; ``mean_speed_1/2_rad_s``: mean |speed| over the hold.
    """

    mode: str
    mean_phase_rad: float
    std_phase_rad: float
    final_phase_rad: float
    drift_rate_rad_s: float
    mean_speed_1_rad_s: float
    mean_speed_2_rad_s: float
    revolutions: float
    t_start_s: float
    t_end_s: float
    samples: int

    def to_dict(self) -> dict[str, float | str | int]:
        """The result as a flat mapping (a row of the results table)."""
        return asdict(self)


def step_result(hold: PairSamples, reference_speed_rad_s: float) -> StepResult:
    """The result of a step from its hold's samples (at least 4); the reference speed decides amplitude death."""
    if hold.t_s.size < 4:
        raise ValueError(f"a hold needs at least 4 samples, got {hold.t_s.size}")
    phi = hold.phi_rad
    cls = classify(hold.t_s, phi, hold.omega_rad_s, reference_speed_rad_s=reference_speed_rad_s,
                   death_window_s=2.0 * math.pi / reference_speed_rad_s)
    # the mean over the hold on the branch the phase holds on (the mean of folded values would bias it)
    mean = math.nan if cls.mode == "drift" else float(fold_phase(float(np.mean(phi))))
    speeds = np.mean(np.abs(hold.omega_rad_s), axis=0)
    return StepResult(
        mode=cls.mode, mean_phase_rad=mean, std_phase_rad=float(np.std(phi)),
        final_phase_rad=float(fold_phase(float(one_revolution_mean(hold)[-1]))),
        drift_rate_rad_s=cls.drift_rate_rad_s, mean_speed_1_rad_s=float(speeds[0]),
        mean_speed_2_rad_s=float(speeds[1]), revolutions=hold.revolutions(),
        t_start_s=float(hold.t_s[0]), t_end_s=float(hold.t_s[-1]), samples=int(hold.t_s.size))
