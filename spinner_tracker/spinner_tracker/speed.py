"""Angular speed from a local straight-line fit of the unwrapped angle over recent frames.

The fit is causal (the last ``window_frames`` trusted samples no older than
``window_s``), weighted equally, so at 3 fps and 7 frames it spans 2 s. The
speed's standard error combines the residual scatter with a floor set by the
angle noise ``theta_sigma_rad``; with fewer than two samples the speed is 0 with
the prior uncertainty ``omega_prior_sigma_rad_s``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


class SpeedEstimator:
    """Least-squares slope of theta(t) over a sliding window."""

    def __init__(
        self,
        window_frames: int = 7,
        window_s: float = 10.0,
        theta_sigma_rad: float = math.radians(0.05),
        omega_prior_sigma_rad_s: float = 1.0,
    ):
        if int(window_frames) < 2:
            raise ValueError(f"speed_window_frames must be >= 2, got {window_frames!r}")
        if not (math.isfinite(window_s) and window_s > 0):
            raise ValueError(f"speed_window_s must be > 0, got {window_s!r}")
        self.window_s = float(window_s)
        self.theta_sigma_rad = float(theta_sigma_rad)
        self.omega_prior_sigma_rad_s = float(omega_prior_sigma_rad_s)
        self._samples: deque[tuple[float, float]] = deque(maxlen=int(window_frames))
        self.omega_rad_s = 0.0
        self.omega_sigma_rad_s = self.omega_prior_sigma_rad_s

    def reset(self) -> None:
        """Forget the history (after an unwrap reset: theta may have jumped by 120 degrees)."""
        self._samples.clear()
        self.omega_rad_s, self.omega_sigma_rad_s = 0.0, self.omega_prior_sigma_rad_s

    @property
    def count(self) -> int:
        return len(self._samples)

    def add(self, t_s: float, theta_rad: float) -> None:
        """Add a trusted sample and refit."""
        self._samples.append((t_s, theta_rad))
        while self._samples and t_s - self._samples[0][0] > self.window_s:
            self._samples.popleft()
        self._fit()

    def _fit(self) -> None:
        if len(self._samples) < 2:
            self.omega_rad_s, self.omega_sigma_rad_s = 0.0, self.omega_prior_sigma_rad_s
            return
        data = np.asarray(self._samples)
        t = data[:, 0] - data[-1, 0]
        y = data[:, 1]
        tc = t - t.mean()
        sxx = float(tc @ tc)
        if sxx <= 0.0:
            return
        slope = float(tc @ (y - y.mean())) / sxx
        n = len(t)
        if n > 2:
            resid = y - (y.mean() + slope * tc)
            scatter = float(resid @ resid) / (n - 2)
        else:
            scatter = 0.0
        self.omega_rad_s = slope
        self.omega_sigma_rad_s = math.sqrt(max(scatter, self.theta_sigma_rad**2) / sxx)
