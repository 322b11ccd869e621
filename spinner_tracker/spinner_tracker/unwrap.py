"""Unwrapping of an angle known modulo 120 degrees, using time stamps and the speed.

Plain ``np.unwrap(3 theta) / 3`` assumes the angle moved less than 60 degrees
between samples; after a gap of a few seconds at ~0.2 rad/s it slips by 120
degrees. Here the next angle is predicted as ``theta_last + omega (t - t_last)``
and the branch ``raw + n 2 pi / 3`` nearest to the prediction is taken. The
prediction's uncertainty grows with the gap,
``sigma_omega dt + alpha_max dt^2 / 2``; when it exceeds ``max_uncertainty_rad``
(default 50 degrees, short of the 60 degrees that make the branch ambiguous; with
the default alpha_max = 0.02 rad/s^2 gaps up to ~9 s are bridged) or
the gap exceeds ``max_gap_s``, the branch cannot be known: the nearest branch is
still taken, but ``reset`` is reported so that a consumer knows the continuity of
theta (by a multiple of 120 degrees) is not guaranteed there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spinner_tracker.angle import PERIOD_RAD
from spinner_tracker.speed import SpeedEstimator


@dataclass(frozen=True)
class UnwrapResult:
    theta_rad: float
    reset: bool
    """True if the branch could not be predicted (first sample, or gap too long)."""


class BranchUnwrapper:
    """Unwraps a stream of angles modulo ``period_rad`` with a speed prediction."""

    def __init__(
        self,
        max_gap_s: float = 60.0,
        max_angular_accel_rad_s2: float = 0.02,
        max_uncertainty_rad: float = math.radians(50.0),
        period_rad: float = PERIOD_RAD,
    ):
        for name, value in (("max_gap_s", max_gap_s), ("max_angular_accel_rad_s2", max_angular_accel_rad_s2),
                            ("max_uncertainty_rad", max_uncertainty_rad), ("period_rad", period_rad)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if max_uncertainty_rad >= 0.5 * period_rad:
            raise ValueError(f"max_uncertainty_rad must be below half the period, got {max_uncertainty_rad!r}")
        self.max_gap_s = max_gap_s
        self.alpha_max = max_angular_accel_rad_s2
        self.max_uncertainty_rad = max_uncertainty_rad
        self.period_rad = period_rad
        self.theta_rad: float | None = None
        self.t_s: float | None = None

    def predict(self, t_s: float, omega_rad_s: float) -> float | None:
        """The angle extrapolated to ``t_s`` from the last accepted sample (None before any)."""
        if self.theta_rad is None or self.t_s is None:
            return None
        return self.theta_rad + omega_rad_s * (t_s - self.t_s)

    def uncertainty_rad(self, t_s: float, omega_sigma_rad_s: float) -> float:
        """Uncertainty of :meth:`predict` at ``t_s``."""
        if self.t_s is None:
            return math.inf
        dt = abs(t_s - self.t_s)
        return omega_sigma_rad_s * dt + 0.5 * self.alpha_max * dt * dt

    def resolve(self, raw_rad: float, t_s: float, omega_rad_s: float, omega_sigma_rad_s: float) -> UnwrapResult:
        """The branch of ``raw_rad`` nearest the prediction, without accepting it."""
        prediction = self.predict(t_s, omega_rad_s)
        if prediction is None:
            return UnwrapResult(raw_rad, True)
        n = round((prediction - raw_rad) / self.period_rad)
        theta = raw_rad + n * self.period_rad
        assert self.t_s is not None
        reset = (t_s - self.t_s > self.max_gap_s
                 or self.uncertainty_rad(t_s, omega_sigma_rad_s) > self.max_uncertainty_rad)
        return UnwrapResult(theta, reset)

    def accept(self, theta_rad: float, t_s: float) -> None:
        """Make an unwrapped sample the new reference."""
        self.theta_rad, self.t_s = theta_rad, t_s



class AngleFollower:
    """Unwrapping plus speed fit, the way the tracker follows one spinner's angle.

    ``resolve`` a raw angle (the branch nearest the speed prediction), then
    ``accept`` it if it is trusted: that moves the reference, and after a reset
    restarts the speed fit (theta may have jumped by a multiple of 120 degrees).
    """

    def __init__(self, unwrapper: BranchUnwrapper, speed: SpeedEstimator):
        self.unwrapper = unwrapper
        self.speed = speed

    @property
    def omega_rad_s(self) -> float:
        return self.speed.omega_rad_s

    def resolve(self, raw_rad: float, t_s: float) -> UnwrapResult:
        return self.unwrapper.resolve(raw_rad, t_s, self.speed.omega_rad_s, self.speed.omega_sigma_rad_s)

    def accept(self, result: UnwrapResult, t_s: float) -> None:
        self.unwrapper.accept(result.theta_rad, t_s)
        if result.reset:
            self.speed.reset()
        self.speed.add(t_s, result.theta_rad)

    def update(self, raw_rad: float, t_s: float) -> UnwrapResult:
        """``resolve`` and ``accept`` a trusted raw angle."""
        result = self.resolve(raw_rad, t_s)
        self.accept(result, t_s)
        return result

    def predict(self, t_s: float) -> float | None:
        """The angle extrapolated to ``t_s`` (None before the first accepted sample)."""
        return self.unwrapper.predict(t_s, self.speed.omega_rad_s)
