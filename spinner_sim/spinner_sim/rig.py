"""The simulated rig: the spinner model advanced in steps, following the shaker (ROS-free).

:class:`SimRig` holds the state (theta, omega) of N spinners and advances it to a
requested simulated time with the model of :mod:`spinner_sim.dynamics`, under a drive
that may change between steps (the shaker's measured frequency and acceleration).

Drive dependence (a documented, parameterised assumption, not from the paper):
- the wave force scales with gamma^2 (F_wave ~ alpha^2 m^2 gamma^2 k_c / (24 sigma)),
  so the kernel is built once per frequency and scaled by (gamma / gamma_ref)^2;
  a frequency change of more than ``f_tolerance_hz`` rebuilds the kernel (<= 0.1 s);
- each spinner's free speed is Omega_n(gamma) = Omega_n,ref (gamma / gamma_ref)^p with
  p = ``free_speed_exponent`` (default 2), at the reference frequency, and zero
  without drive (gamma = 0, or while the shaker reports a fault).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import DOP853, RK45, OdeSolver

from .dynamics import SpinnerModel
from .params import TORQUE_METHODS, Drive, SimParams


@dataclass(frozen=True)
class DriveAssumption:
    """How the drive enters: reference acceleration (g), free-speed exponent, frequency tolerance (Hz)."""

    gamma_ref_g: float = 1.6
    free_speed_exponent: float = 2.0
    f_tolerance_hz: float = 0.05

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gamma_ref_g) and self.gamma_ref_g > 0):
            raise ValueError(f"gamma_ref_g must be > 0, got {self.gamma_ref_g!r}")
        if not (math.isfinite(self.free_speed_exponent) and self.free_speed_exponent >= 0):
            raise ValueError(f"free_speed_exponent must be >= 0, got {self.free_speed_exponent!r}")
        if not (math.isfinite(self.f_tolerance_hz) and self.f_tolerance_hz > 0):
            raise ValueError(f"f_tolerance_hz must be > 0, got {self.f_tolerance_hz!r}")


ACTIVE_SHAKER_STATES = (1, 2, 3)
"""``shaker/state`` states in which the bath is driven: STATE_RAMPING, STATE_HOLDING, STATE_STOPPING."""
HOLDING_SHAKER_STATE = 2
"""``shaker/state``'s STATE_HOLDING: the drive is at its set point."""


def measured_drive(state: int, measurement_valid: bool, frequency_hz: float, gamma_meas_g: float,
                   fallback_frequency_hz: float) -> tuple[float, float]:
    """(frequency Hz, acceleration g) a ``shaker/state`` message stands for: its measured acceleration while
    the shaker drives and the measurement is valid, else 0 g; its frequency, or ``fallback_frequency_hz`` when
    it reports none."""
    active = state in ACTIVE_SHAKER_STATES
    gamma = gamma_meas_g if (active and measurement_valid and math.isfinite(gamma_meas_g)) else 0.0
    f = frequency_hz if (math.isfinite(frequency_hz) and frequency_hz > 0) else fallback_frequency_hz
    return float(f), max(0.0, float(gamma))


class SimRig:
    """N spinners on fixed centres, advanced step by step under a changing drive.

    ``params`` gives the spinners, fluid and constants; its ``drive`` is the initial
    drive, and each spinner's ``free_speed_rad_s`` is the free speed at gamma_ref.
    ``method_torques``: "direct" point-pair sums or "map" (a torque map per frequency;
    see :class:`.dynamics.SpinnerModel`).
    Times are simulated seconds from the start (``t_s``).
    """

    def __init__(self, params: SimParams, assumption: DriveAssumption | None = None,
                 method_torques: str = "direct") -> None:
        if method_torques not in TORQUE_METHODS:
            raise ValueError(f"method_torques must be one of {TORQUE_METHODS}, got {method_torques!r}")
        self.assumption = assumption or DriveAssumption()
        self.method_torques = method_torques
        self.params = params
        self.t_s = 0.0
        self._model_frequency_hz = float("nan")
        self._model: SpinnerModel | None = None
        self.gamma_g = params.drive.gamma_g
        self.frequency_hz = params.drive.frequency_hz
        self._build(self.frequency_hz)
        self.y = self._model.initial_state()
        self.kernel_builds = 1
        self._solver: OdeSolver | None = None
        self._last_step_s: float | None = None

    @property
    def n(self) -> int:
        """Number of spinners."""
        return self.params.n

    @property
    def theta_rad(self) -> np.ndarray:
        """Unwrapped angles (N,), rad, counter-clockwise seen from above."""
        return self.y[: self.n].copy()

    @property
    def omega_rad_s(self) -> np.ndarray:
        """Angular speeds (N,), rad/s."""
        return self.y[self.n :].copy()

    def _build(self, frequency_hz: float) -> None:
        drive = Drive(frequency_hz=frequency_hz, gamma_g=self.assumption.gamma_ref_g)
        self._model = SpinnerModel(self.params.replace(drive=drive), torques=self.method_torques)
        self._model_frequency_hz = frequency_hz

    def set_drive(self, frequency_hz: float, gamma_g: float) -> None:
        """Apply a new drive (Hz, g) from now on; rebuilds the kernel only if the frequency moved."""
        if not (math.isfinite(frequency_hz) and frequency_hz > 0):
            raise ValueError(f"drive frequency must be > 0 Hz, got {frequency_hz!r}")
        if not (math.isfinite(gamma_g) and gamma_g >= 0):
            raise ValueError(f"drive acceleration must be >= 0 g, got {gamma_g!r}")
        if abs(frequency_hz - self._model_frequency_hz) > self.assumption.f_tolerance_hz:
            self._build(frequency_hz)
            self.kernel_builds += 1
        if (frequency_hz, gamma_g) != (self.frequency_hz, self.gamma_g):
            self._solver = None  # the right-hand side changed: restart the integrator from the present state
        self.frequency_hz, self.gamma_g = float(frequency_hz), float(gamma_g)

    def free_speeds_rad_s(self) -> np.ndarray:
        """Free speeds under the present drive (N,), rad/s."""
        ratio = self.gamma_g / self.assumption.gamma_ref_g
        return self._model.free_speed_rad_s * ratio**self.assumption.free_speed_exponent

    def _rhs(self, _t: float, y: np.ndarray) -> np.ndarray:
        n = self.n
        scale = (self.gamma_g / self.assumption.gamma_ref_g) ** 2
        omega = y[n:]
        tau = self._model.torques(y[:n]) * scale if scale > 0.0 else 0.0
        domega = (self.free_speeds_rad_s() - omega) / self.params.tau_nu_s + tau / self.params.inertia_g_mm2
        return np.concatenate([omega, domega])

    def advance_to(self, t_s: float) -> None:
        """Integrate from the present time to ``t_s`` (s) under the present drive.

        One Dormand-Prince solver (the configured method and tolerances) runs on for
        as long as the drive stays the same, taking its own adaptive steps; states
        between its steps come from its dense-output interpolant, so stepping the rig
        finely (clock ticks, frames) costs no extra right-hand-side evaluations.
        """
        if t_s < self.t_s:
            raise ValueError(f"cannot advance backwards from {self.t_s} s to {t_s} s")
        if t_s == self.t_s:
            return
        if self._solver is None:
            opts = self.params.integrator
            method = {"RK45": RK45, "DOP853": DOP853}[opts.method]
            self._solver = method(self._rhs, self.t_s, self.y, t_bound=np.inf, rtol=opts.rtol, atol=opts.atol,
                                  first_step=self._last_step_s)
        solver = self._solver
        while solver.t < t_s:
            solver.step()
            if solver.status == "failed":
                self._solver = None
                raise RuntimeError(f"integration failed at t = {solver.t} s")
            self._last_step_s = solver.step_size
        self.y = solver.y.copy() if solver.t == t_s else solver.dense_output()(t_s)
        self.t_s = float(t_s)

    def reset(self, theta_rad: np.ndarray | None = None, omega_rad_s: np.ndarray | None = None,
              restart_time: bool = False) -> None:
        """Set the state; empty/None keeps the configured initial angles / uses the free speeds."""
        theta = self._model.initial_state()[: self.n] if theta_rad is None or len(theta_rad) == 0 else theta_rad
        omega = self.free_speeds_rad_s() if omega_rad_s is None or len(omega_rad_s) == 0 else omega_rad_s
        theta, omega = np.asarray(theta, dtype=float), np.asarray(omega, dtype=float)
        for name, v in (("theta_rad", theta), ("omega_rad_s", omega)):
            if v.shape != (self.n,):
                raise ValueError(f"{name} must hold {self.n} values, got {v.size}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite, got {v.tolist()}")
        self.y = np.concatenate([theta, omega])
        self._solver = None
        if restart_time:
            self.t_s = 0.0
