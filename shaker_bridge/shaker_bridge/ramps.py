"""Set-point ramps: approach from below at a configurable rate, slow over the final fraction.

A ramp always ends by rising to its target (never overshooting it): a lower
target is first passed by going down to ``(1 - final_fraction)`` x target, then
approached upwards at the slow rate.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SetpointRamp:
    """Ramp of the acceleration set point (g). Rates in g/s; ``final_fraction`` of the target is slow."""

    rate_g_s: float = 0.2
    final_fraction: float = 0.02
    slow_factor: float = 0.1
    value_g: float = 0.0
    target_g: float = 0.0
    _below_reached: bool = True

    def __post_init__(self) -> None:
        if not self.rate_g_s > 0:
            raise ValueError(f"rate_g_s must be > 0, got {self.rate_g_s!r}")
        if not 0 <= self.final_fraction < 1:
            raise ValueError(f"final_fraction must be in [0, 1), got {self.final_fraction!r}")
        if not 0 < self.slow_factor <= 1:
            raise ValueError(f"slow_factor must be in (0, 1], got {self.slow_factor!r}")

    def set_target(self, target_g: float, rate_g_s: float | None = None) -> None:
        """New target; a target below the current value is approached from below."""
        if target_g < 0:
            raise ValueError(f"target_g must be >= 0, got {target_g!r}")
        if rate_g_s is not None:
            if not rate_g_s > 0:
                raise ValueError(f"ramp_g_s must be > 0, got {rate_g_s!r}")
            self.rate_g_s = rate_g_s
        self.target_g = target_g
        self._below_reached = self.value_g <= self._knee()

    def _knee(self) -> float:
        return (1.0 - self.final_fraction) * self.target_g

    @property
    def done(self) -> bool:
        """True once the value sits at the target."""
        return self.value_g == self.target_g

    def advance(self, dt_s: float) -> float:
        """Move the value by one time step; return it."""
        knee = self._knee()
        if not self._below_reached:
            self.value_g = max(knee, self.value_g - self.rate_g_s * dt_s)
            self._below_reached = self.value_g <= knee
            return self.value_g
        if self.value_g < knee:
            self.value_g = min(knee, self.value_g + self.rate_g_s * dt_s)
        else:
            self.value_g = min(self.target_g, self.value_g + self.slow_factor * self.rate_g_s * dt_s)
        return self.value_g
