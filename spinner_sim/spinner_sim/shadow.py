"""The shadow simulation: the model run alongside the experiment, predicting it (ROS-free).

A :class:`Shadow` is fed what the rig measures, in time order: the drive (``drive``:
frequency_hz, gamma_g, as ``shaker/state`` reports it) and the spinners' angles and
speeds at the tracker's frame times (``measure``). Once per revolution (at the fitted
mean free speed; or every ``period_s``) it starts the model at the latest measured
state and integrates ``horizon_s`` ahead (:class:`spinner_sim.rig.SimRig`: the simulated
rig's own model, integrator and drive law), the drive held at its last measured value.
The prediction (:class:`Prediction`) holds phi(t) = theta_2 - theta_1 at the frame
times ahead (t0 + k / frame_rate_hz), the predicted mode and folded mean phase of the
predicted record (:func:`spinner_common.phase.classify`, the analysis' own rules) and
the predicted time to lock. When a predicted instant arrives, the measured phi is
compared with every prediction covering it (:class:`Comparison`: measured minus
predicted, wrapped into [-pi/3, pi/3) as phases are modulo the three-fold symmetry,
with its lead time). When the RMS of the errors over the last ``divergence_s`` of
measured time exceeds ``tolerance_rad``, the experiment has left the model
(``diverged``).

The free speeds (how they are fitted): the model's equation of motion
theta_n'' = (Omega_n - theta_n') / tau_nu + tau_n(theta) / I, integrated over the
measurements since the drive last changed (window [t_a, t_b] of length T), gives

    Omega_n = (theta_n(t_b) - theta_n(t_a)) / T + tau_nu (omega_n(t_b) - omega_n(t_a)) / T
              - (tau_nu / I) (1/T) integral tau_n(theta(t)) dt,

with the wave torque tau_n evaluated by the model at the measured angles (trapezoid
rule over the frames, at the measured drive). It uses no derivative of a measured
signal, so tracker noise averages out over the window; the speed term is weighted by
tau_nu / T (0.53 s / 20 s). The window holds the frames of the last ``fit_window_s``
(20 s) measured while the shaker held one drive: it restarts when the drive changes
(frequency by more than 0.05 Hz or acceleration by more than ``drive_tolerance``
relative) or stops being steady (a ramp), so a start-up or a drive the plant took up
late leaves the fit after ``fit_window_s``. Until the window spans ``fit_min_s``, and
with ``fit`` off, the shadow uses the believed free speeds (the rig's calibrated ones,
scaled to the drive by the calibrated law Omega_ref (gamma / gamma_ref)^p). While the
shaker ramps (not steady) no prediction is made. Times are seconds on the
measurement's clock; angles in rad; speeds rad/s.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from spinner_common.phase import (
    ANTI_PHASE_RAD,
    MODE_TOLERANCE_RAD,
    SYMMETRY_PERIOD_RAD,
    classify,
    fold_phase,
)

from .dynamics import SpinnerModel
from .params import Drive, SimParams
from .rig import DriveAssumption, SimRig


@dataclass(frozen=True)
class ShadowSettings:
    """How the shadow predicts and judges (seconds, rad).

    ``horizon_s``: how far ahead each prediction reaches; ``frame_rate_hz``: the
    tracker's rate (the predicted instants); ``period_s``: time between predictions
    (None: one revolution at the mean |fitted free speed|); ``fit``: fit the free speeds
    from the run so far, over the last ``fit_window_s`` at most; ``fit_min_s``: the shortest fit window used;
    ``tolerance_rad``
    and ``divergence_s``: the error RMS over that much measured time above which the
    shadow flags a divergence (needs errors spanning at least half of it);
    ``drive_tolerance``: relative acceleration change that restarts the fit.
    """

    horizon_s: float = 60.0
    frame_rate_hz: float = 3.0
    period_s: float | None = None
    fit: bool = True
    fit_min_s: float = 10.0
    fit_window_s: float = 20.0
    tolerance_rad: float = 0.1
    divergence_s: float = 30.0
    drive_tolerance: float = 0.02

    def __post_init__(self) -> None:
        for name in ("horizon_s", "frame_rate_hz", "fit_min_s", "fit_window_s", "tolerance_rad", "divergence_s",
                     "drive_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if self.period_s is not None and not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f"period_s must be > 0 (or None: once per revolution), got {self.period_s!r}")


@dataclass(frozen=True)
class Prediction:
    """One prediction, made from the state measured at ``t0_s``.

    ``t_s`` (K,): the predicted instants t0 + k / frame_rate_hz, k = 1..K, up to the
    horizon; ``theta_rad`` (K, N), ``omega_rad_s`` (K, N), ``phi_rad`` (K,) =
    theta_2 - theta_1 (continuing the measured phi at t0); ``free_speeds_rad_s`` (N,):
    those used, at the drive ``frequency_hz``, ``gamma_g``; ``fitted``: whether they
    came from the fit; ``mode`` / ``mean_phase_rad``: the predicted record classified
    (:func:`spinner_common.phase.classify`); ``time_to_lock_s``: from t0 until phi
    stays within pi/12 of the predicted mode's phase (0 if it already is, NaN if it
    does not within the horizon or the pair drifts); ``cpu_s``: the CPU time it took (process time, s).
    """

    t0_s: float
    t_s: np.ndarray
    theta_rad: np.ndarray
    omega_rad_s: np.ndarray
    phi_rad: np.ndarray
    free_speeds_rad_s: np.ndarray
    fitted: bool
    frequency_hz: float
    gamma_g: float
    mode: str
    mean_phase_rad: float
    time_to_lock_s: float
    cpu_s: float

    @property
    def horizon_s(self) -> float:
        return float(self.t_s[-1] - self.t0_s)

    def phi_at(self, t_s: float, phi0_rad: float) -> float:
        """Predicted phi at ``t_s`` in (t0, t_end] (linear between predicted instants; ``phi0_rad`` at t0)."""
        return float(np.interp(t_s, np.concatenate([[self.t0_s], self.t_s]), np.concatenate([[phi0_rad],
                                                                                              self.phi_rad])))


@dataclass(frozen=True)
class Comparison:
    """A measured frame against a prediction: ``error_rad`` = measured - predicted phi, wrapped into
    [-pi/3, pi/3); ``lead_s`` = t_s - the prediction's t0_s."""

    t_s: float
    lead_s: float
    phi_measured_rad: float
    phi_predicted_rad: float
    error_rad: float


@dataclass
class ShadowStep:
    """What one measurement produced: comparisons with the predictions covering it, a new prediction
    (or None), and whether the shadow is (now) diverged."""

    comparisons: list[Comparison] = field(default_factory=list)
    prediction: Prediction | None = None
    diverged: bool = False
    recent_rms_rad: float = math.nan


def wrap_phase(delta_rad: float | np.ndarray) -> float | np.ndarray:
    """A phase difference wrapped into [-pi/3, pi/3) (modulo the three-fold symmetry period 2 pi/3)."""
    out = np.mod(np.asarray(delta_rad, dtype=float) + ANTI_PHASE_RAD, SYMMETRY_PERIOD_RAD) - ANTI_PHASE_RAD
    return float(out) if np.ndim(out) == 0 else out


def time_to_lock(t_s: np.ndarray, phi_rad: np.ndarray, mode: str, mean_phase_rad: float,
                 tolerance_rad: float = MODE_TOLERANCE_RAD) -> float:
    """Seconds from ``t_s[0]`` until the folded phi stays within ``tolerance_rad`` of the mode's phase
    (0 in-phase, pi/3 anti-phase, the mean phase otherwise); NaN for a drift or when it never does."""
    if mode == "drift" or not math.isfinite(mean_phase_rad):
        return math.nan
    target = {"in-phase": 0.0, "anti-phase": ANTI_PHASE_RAD}.get(mode, mean_phase_rad)
    outside = np.abs(np.asarray(fold_phase(phi_rad)) - target) > tolerance_rad
    if not outside.any():
        return 0.0
    last = int(np.flatnonzero(outside)[-1])
    return math.nan if last == outside.size - 1 else float(t_s[last + 1] - t_s[0])


class FreeSpeedFit:
    """The free speeds from the frames of the last ``window_s`` under one drive (the integral of the equation of
    motion, see the module's docstring); ``add`` each frame in time order, ``speeds`` once ``span_s`` > 0."""

    def __init__(self, model: SpinnerModel, torque_scale: float, tau_nu_s: float, inertia_g_mm2: float,
                 window_s: float) -> None:
        self.model, self.torque_scale = model, torque_scale
        self.tau_nu_s, self.inertia_g_mm2, self.window_s = tau_nu_s, inertia_g_mm2, window_s
        self.frames: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = deque()
        # (t_s, theta, omega, torque, integral of the torque from the first frame ever added to t_s)

    @property
    def span_s(self) -> float:
        return self.frames[-1][0] - self.frames[0][0] if self.frames else 0.0

    def add(self, t_s: float, theta_rad: np.ndarray, omega_rad_s: np.ndarray) -> None:
        tau = self.model.torques(theta_rad) * self.torque_scale if self.torque_scale > 0.0 else np.zeros(theta_rad.size)
        integral = np.zeros(theta_rad.size)
        if self.frames:
            t_prev, _, _, tau_prev, integral_prev = self.frames[-1]
            integral = integral_prev + 0.5 * (tau + tau_prev) * (t_s - t_prev)
        self.frames.append((t_s, theta_rad, omega_rad_s, tau, integral))
        while t_s - self.frames[0][0] > self.window_s + 1e-9:
            self.frames.popleft()

    def speeds(self) -> np.ndarray:
        """Fitted free speeds (N,), rad/s, at the drive the frames were measured under."""
        (t_a, th_a, om_a, _, i_a), (t_b, th_b, om_b, _, i_b) = self.frames[0], self.frames[-1]
        span = t_b - t_a
        return ((th_b - th_a) + self.tau_nu_s * (om_b - om_a)) / span \
            - (self.tau_nu_s / self.inertia_g_mm2) * (i_b - i_a) / span


class Shadow:
    """The model in the loop for one rig (see the module's docstring).

    ``params``: the rig as believed (spinners with their calibrated free speeds at
    ``assumption.gamma_ref_g``, tau_nu, fluid; its drive is replaced by the measured one);
    ``assumption``: the calibrated drive law; ``method_torques``: as the simulated rig's.
    """

    def __init__(self, params: SimParams, assumption: DriveAssumption | None = None,
                 settings: ShadowSettings | None = None, method_torques: str = "direct") -> None:
        if params.n < 2:
            raise ValueError("the shadow predicts a pair's phase: it needs at least two spinners")
        self.params = params
        self.assumption = assumption or DriveAssumption()
        self.settings = settings or ShadowSettings()
        self.method_torques = method_torques
        self.frequency_hz = float(params.drive.frequency_hz)
        self.gamma_g = 0.0
        self._model: SpinnerModel | None = None
        self._model_frequency_hz = math.nan
        self.fit: FreeSpeedFit | None = None
        self.pending: list[tuple[Prediction, float]] = []  # (prediction, measured phi at its t0)
        self.recent: list[tuple[float, float]] = []  # (t_s, error_rad) within divergence_s
        self.last_prediction_t_s = -math.inf
        self.last: tuple[float, np.ndarray, np.ndarray] | None = None
        self.diverged = False
        self.steady = True

    # --- inputs ----------------------------------------------------------------------------
    def drive(self, frequency_hz: float, gamma_g: float, steady: bool = True) -> None:
        """The measured drive (Hz, g) from now on; a change beyond the tolerances restarts the fit. ``steady``:
        whether the shaker holds it (not ramping): the shadow predicts only under a steady drive, as it holds
        the drive constant over the horizon."""
        if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
            raise ValueError(f"drive frequency must be > 0 Hz, got {frequency_hz!r}")
        gamma_g = max(0.0, float(gamma_g)) if math.isfinite(gamma_g) else 0.0
        moved = (abs(frequency_hz - self.frequency_hz) > self.assumption.f_tolerance_hz
                 or abs(gamma_g - self.gamma_g) > self.settings.drive_tolerance * max(self.gamma_g, 1e-9))
        if moved or self.fit is None or (steady and not self.steady):
            self.frequency_hz, self.gamma_g = float(frequency_hz), gamma_g
            self.fit = self._new_fit()
        self.steady = bool(steady)

    def measure(self, t_s: float, theta_rad: np.ndarray, omega_rad_s: np.ndarray, predict: bool | None = None,
                horizon_s: float | None = None, unwrap_reset: bool = False) -> ShadowStep:
        """One measured frame (time order): compare it with the predictions covering it, fit, and predict from it
        when ``predict`` says so (None: on the schedule, once per ``period_s``), ``horizon_s`` ahead (None: the
        settings'). Before any :meth:`drive`, the believed drive (``params.drive``) is taken as steady.
        ``unwrap_reset``: the tracker restarted an angle's unwrapping at this frame (its angle jumped by a
        multiple of 2 pi/3): the fit's window restarts here."""
        theta = np.asarray(theta_rad, dtype=float)
        omega = np.asarray(omega_rad_s, dtype=float)
        if theta.shape != (self.params.n,) or omega.shape != (self.params.n,):
            raise ValueError(f"theta_rad and omega_rad_s must hold {self.params.n} values, got {theta.shape}, "
                             f"{omega.shape}")
        if self.last is not None and t_s <= self.last[0]:
            raise ValueError(f"measurements must come in time order: {t_s} s after {self.last[0]} s")
        if self.fit is None:
            self.drive(self.params.drive.frequency_hz, self.params.drive.gamma_g)
        step = ShadowStep(comparisons=self._compare(t_s, float(theta[1] - theta[0])))
        if unwrap_reset:
            self.fit = self._new_fit()
        if self.steady:
            self.fit.add(t_s, theta, omega)
        self.last = (t_s, theta, omega)
        if predict is None:
            predict = t_s - self.last_prediction_t_s >= self.period_s() - 0.5 / self.settings.frame_rate_hz
        if predict and self.gamma_g > 0.0 and self.steady:
            step.prediction = self.predict(horizon_s)
            self.pending.append((step.prediction, float(theta[1] - theta[0])))
            self.last_prediction_t_s = t_s
        step.diverged, step.recent_rms_rad = self.diverged, self.recent_rms_rad()
        return step

    # --- the model -------------------------------------------------------------------------
    def _new_fit(self) -> FreeSpeedFit:
        if abs(self.frequency_hz - self._model_frequency_hz) > self.assumption.f_tolerance_hz or self._model is None:
            drive = Drive(frequency_hz=self.frequency_hz, gamma_g=self.assumption.gamma_ref_g)
            self._model = SpinnerModel(self.params.replace(drive=drive), torques=self.method_torques)
            self._model_frequency_hz = self.frequency_hz
        scale = (self.gamma_g / self.assumption.gamma_ref_g) ** 2
        return FreeSpeedFit(self._model, scale, self.params.tau_nu_s, self.params.inertia_g_mm2,
                            self.settings.fit_window_s)

    def believed_free_speeds_rad_s(self) -> np.ndarray:
        """The calibrated free speeds at the present drive (N,), rad/s."""
        ratio = self.gamma_g / self.assumption.gamma_ref_g
        return np.array([s.free_speed_rad_s for s in self.params.spinners]) * ratio**self.assumption.free_speed_exponent

    def free_speeds_rad_s(self) -> tuple[np.ndarray, bool]:
        """The free speeds the next prediction uses (N,), rad/s, and whether they are fitted."""
        if self.settings.fit and self.fit is not None and self.fit.span_s >= self.settings.fit_min_s:
            return self.fit.speeds(), True
        return self.believed_free_speeds_rad_s(), False

    def period_s(self) -> float:
        """Seconds between predictions: ``settings.period_s`` or one revolution at the mean |free speed|."""
        if self.settings.period_s is not None:
            return self.settings.period_s
        speed = float(np.mean(np.abs(self.free_speeds_rad_s()[0])))
        return 2.0 * math.pi / speed if speed > 0.0 else self.settings.horizon_s

    def predict(self, horizon_s: float | None = None) -> Prediction:
        """Integrate ``horizon_s`` (default: the settings') ahead from the last measured state under the last
        measured drive."""
        if self.last is None:
            raise ValueError("no measured state to start the prediction from")
        start = time.process_time()
        t0, theta, omega = self.last
        free, fitted = self.free_speeds_rad_s()
        ratio = self.gamma_g / self.assumption.gamma_ref_g
        law = ratio**self.assumption.free_speed_exponent if ratio > 0.0 else 0.0
        ref_speeds = free / law if law > 0.0 else free
        spinners = tuple(dataclasses.replace(s, free_speed_rad_s=float(w))
                         for s, w in zip(self.params.spinners, ref_speeds, strict=True))
        rig = SimRig(self.params.replace(spinners=spinners), self.assumption, self.method_torques)
        rig.set_drive(self.frequency_hz, self.gamma_g)
        rig.reset(theta, omega)
        horizon = self.settings.horizon_s if horizon_s is None else float(horizon_s)
        k = np.arange(1, max(1, math.floor(horizon * self.settings.frame_rate_hz + 1e-9)) + 1)
        offsets = k / self.settings.frame_rate_hz
        th = np.empty((k.size, self.params.n))
        om = np.empty_like(th)
        for i, dt in enumerate(offsets):
            rig.advance_to(float(dt))
            th[i], om[i] = rig.theta_rad, rig.omega_rad_s
        phi = th[:, 1] - th[:, 0]
        mode, mean_phase, lock = _predicted_outcome(np.concatenate([[0.0], offsets]),
                                                    np.concatenate([[theta[1] - theta[0]], phi]),
                                                    np.vstack([omega, om]))
        return Prediction(t0_s=t0, t_s=t0 + offsets, theta_rad=th, omega_rad_s=om, phi_rad=phi,
                          free_speeds_rad_s=free, fitted=fitted, frequency_hz=self.frequency_hz,
                          gamma_g=self.gamma_g, mode=mode, mean_phase_rad=mean_phase, time_to_lock_s=lock,
                          cpu_s=time.process_time() - start)

    # --- judging ---------------------------------------------------------------------------
    def _compare(self, t_s: float, phi_measured: float) -> list[Comparison]:
        out = []
        for pred, phi0 in self.pending:
            if pred.t0_s < t_s <= pred.t_s[-1] + 1e-6:
                predicted = pred.phi_at(t_s, phi0)
                out.append(Comparison(t_s, t_s - pred.t0_s, phi_measured, predicted,
                                      wrap_phase(phi_measured - predicted)))
        self.pending = [(p, phi0) for p, phi0 in self.pending if p.t_s[-1] + 1e-6 > t_s]
        self.recent += [(c.t_s, c.error_rad) for c in out]
        self.recent = [(t, e) for t, e in self.recent if t > t_s - self.settings.divergence_s]
        if self.recent:
            span = t_s - self.recent[0][0]
            self.diverged = span >= 0.5 * self.settings.divergence_s and \
                self.recent_rms_rad() > self.settings.tolerance_rad
        return out

    def recent_rms_rad(self) -> float:
        """RMS of the prediction errors over the last ``divergence_s`` of measured time (NaN: none yet)."""
        if not self.recent:
            return math.nan
        return float(np.sqrt(np.mean(np.square([e for _, e in self.recent]))))


def _predicted_outcome(t_s: np.ndarray, phi_rad: np.ndarray, omega_rad_s: np.ndarray) -> tuple[str, float, float]:
    """(mode, folded mean phase, time to lock) of a predicted record by the analysis' rules."""
    cls = classify(t_s, phi_rad, omega_rad_s)
    return cls.mode, cls.mean_phase_rad, time_to_lock(t_s, phi_rad, cls.mode, cls.mean_phase_rad)
