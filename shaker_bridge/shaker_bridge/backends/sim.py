"""Simulated rig: a seeded, faster-than-real-time shaker plant behind the backend interface.

Signal path per sample (all vectorised per block)::

    drive u (V) -> amplifier: clip at amp_clip_v, gain drift and steps
      -> shaker force nonlinearity x + h2 x^2 + h3 x^3 (2nd/3rd harmonics growing with amplitude)
      -> linear dynamics (ZOH-exact): suspension mode (8 Hz) and platform/stinger mode (450 Hz),
         acceleration per volt gain_g_per_v well above the suspension mode
      -> platform acceleration a (g); sensor i sees a (1 -/+ rocking/2), sensor 1 delayed by
         rocking_delay_s (a phase difference of ~0.1 deg at 90 Hz), + f/2 Faraday term
      -> sensor i: sign x true sensitivity (nominal with a seeded error) + noise (g),
         DC offset, 50 Hz pickup, ADC clip and quantisation.

Fault and disturbance hooks are named and documented in :data:`SIM_HOOKS`; schedule
them with :meth:`SimBackend.inject` (the plant is never edited by hand).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from spinner_common.params import ParamSpec

from shaker_bridge.backends.base import AcquiredBlock, BackendError, BackendStallError, ShakerBackend
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from shaker_bridge.safety import FaradayTable

SIM_HOOKS: dict[str, str] = {
    "gain_step": "plant gain x (1 + fraction) from then on (default fraction=0.02): a disturbance, not a fault",
    "load_step": "fluid loading step: plant gain x (1 + fraction) (default -0.01): a disturbance",
    "gain_surge": "plant gain x (1 + fraction) (default 0.3): pushes gamma over the safety ceiling",
    "open_loop": "plant gain x fraction (default 0.2): amplifier/stinger failing, drive no longer reaches the bath",
    "accel_loss": "sensor `channel` (default 1) goes silent (0 V plus ADC noise): dead IEPE sensor",
    "accel_open": "sensor `channel` (default 1) open circuit: silent and flagged by open-channel detection",
    "accel_disagree": "sensor `channel` (default 1) sensitivity x (1 + fraction) (default 0.03)",
    "accel_polarity": "sensor `channel` (default 1) sign inverted (swapped polarity, 180 deg)",
    "adc_clip": "ADC full scale of `channel` (default 0) drops to range_v (default 0.1 V = 1 g): the signal clips",
    "daq_stall": "exchange raises BackendStallError for duration_s (default 0.3 s); output halts at zero",
    "daq_error": "exchange raises BackendError once; output halts at zero until recover()",
    "faraday": "Faraday threshold of the simulated bath x factor (default 0.7): f/2 waves appear",
}

_DEFAULTS: dict[str, dict[str, float]] = {
    "gain_step": {"fraction": 0.02},
    "load_step": {"fraction": -0.01},
    "gain_surge": {"fraction": 0.3},
    "open_loop": {"fraction": 0.2},
    "accel_loss": {"channel": 1},
    "accel_open": {"channel": 1},
    "accel_disagree": {"channel": 1, "fraction": 0.03},
    "accel_polarity": {"channel": 1},
    "adc_clip": {"channel": 0, "range_v": 0.1},
    "daq_stall": {"duration_s": 0.3},
    "daq_error": {},
    "faraday": {"factor": 0.7},
}


@dataclass(frozen=True)
class SimPlant:
    """Parameters of the simulated plant (units in the names; defaults are 'realistic').

    Sensor sensitivities are ``nominal x (1 + e_i)``, e_i ~ N(0, sensitivity_error_sigma)
    drawn from the seed; the commissioned calibration is
    :meth:`SimBackend.true_calibration`.
    """

    gain_g_per_v: float = 1.0
    suspension_hz: float = 8.0
    suspension_zeta: float = 0.1
    platform_mode_hz: float = 450.0
    platform_zeta: float = 0.05
    amp_clip_v: float = 9.0
    drift_fraction: float = 0.03
    drift_period_s: float = 240.0
    h2_per_v: float = 0.021
    h3_per_v2: float = 0.010
    rocking_fraction: float = 0.004
    rocking_delay_s: float = 3e-6
    nominal_sensitivity_v_per_g: float = 0.1
    sensitivity_error_sigma: float = 0.02
    sensor_sign: tuple[int, int] = (1, 1)
    noise_g: float = 0.003
    dc_offset_v: tuple[float, float] = (0.004, -0.003)
    mains_hz: float = 50.0
    mains_g: float = 0.002
    adc_bits: int = 16
    faraday_table: FaradayTable | None = field(default=None, compare=False)
    faraday_max_g: float = 0.05
    faraday_tau_s: float = 0.3


@dataclass
class _Event:
    name: str
    t_s: float
    params: dict[str, float]


class SimBackend(ShakerBackend):
    """Simulated rig with the constructor of :class:`ShakerBackend` plus ``seed`` and ``plant``.

    Parameters
    ----------
    sample_rate_hz, block_s, drive_limit_v, ai_range_v, latency_blocks
        As for every backend (see :class:`ShakerBackend`).
    seed : int, default 0
        Seeds sensitivity errors, noise, drift and pickup phases.
    plant : SimPlant
        Plant parameters.
    """

    PARAMS = (ParamSpec("seed", 0, "seed of the simulated plant", 0, 2**31 - 1),)
    paced_by_node_clock = True
    default_drive_map = DEFAULT_SIM_MAP
    knows_its_calibration = True

    def __init__(
        self,
        sample_rate_hz: float = 10_000.0,
        block_s: float = 0.05,
        drive_limit_v: float = 10.0,
        ai_range_v: float = 5.0,
        latency_blocks: int = 1,
        *,
        seed: int = 0,
        plant: SimPlant | None = None,
    ) -> None:
        from scipy import signal  # here, not at the top: reading PARAMS (the run's checks) stays quick

        super().__init__(sample_rate_hz, block_s, drive_limit_v, ai_range_v, latency_blocks)
        self.plant = plant or SimPlant()
        p = self.plant
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        err = self._rng.normal(0.0, p.sensitivity_error_sigma, 2)
        self.true_sensitivity_v_per_g = tuple(float(p.nominal_sensitivity_v_per_g * (1 + e)) for e in err)
        self._drift_phase = float(self._rng.uniform(0, 2 * np.pi))
        self._mains_phase = self._rng.uniform(0, 2 * np.pi, 2)
        self._faraday = p.faraday_table if p.faraday_table is not None else FaradayTable.load()
        dt = 1.0 / self.sample_rate_hz
        w1, w2 = 2 * np.pi * p.suspension_hz, 2 * np.pi * p.platform_mode_hz
        poles = np.concatenate([np.roots([1, 2 * p.suspension_zeta * w1, w1**2]),
                                np.roots([1, 2 * p.platform_zeta * w2, w2**2])])
        with warnings.catch_warnings():  # the intermediate tf form is ill-conditioned; the zpk result is fine
            warnings.simplefilter("ignore", signal.BadCoefficients)
            zd, pd, kd, _ = signal.cont2discrete(([0.0, 0.0], poles, p.gain_g_per_v * w2**2), dt, method="zoh")
        self._sos = signal.zpk2sos(np.asarray(zd).ravel(), pd, kd)
        self._sosfilt = signal.sosfilt
        self._events: list[_Event] = []
        self._running = False
        self._halted = False
        self._reset_state()

    def _reset_state(self) -> None:
        self._zi = np.zeros((self._sos.shape[0], 2))
        self._queue = [np.zeros(self.block_size) for _ in range(self.latency_blocks)]
        self._sub_amp_g = 0.0
        self._sub_phase_cycles = 0.0
        self._last_accel_g = 0.0
        self._blocks_read = 0

    def true_calibration(self):
        """The commissioned calibration: true sensitivities and signs of the two sensors."""
        from shaker_bridge.estimator import SensorCalibration

        return SensorCalibration(self.true_sensitivity_v_per_g, self.plant.sensor_sign)

    def commissioned_calibration(self):
        """The simulated rig is commissioned exactly: its true calibration."""
        return self.true_calibration()

    def device_info(self) -> dict[str, object]:
        """The simulated plant: backend ``sim``, its seed, simulated."""
        return {"backend": "sim", "seed": self.seed, "simulated": True}

    def inject(self, name: str, at_s: float, **params: float) -> None:
        """Schedule hook ``name`` (see :data:`SIM_HOOKS`) at sample-clock time ``at_s``."""
        if name not in SIM_HOOKS:
            raise ValueError(f"unknown sim hook {name!r}; known: {', '.join(SIM_HOOKS)}")
        unknown = set(params) - set(_DEFAULTS[name])
        if unknown:
            raise ValueError(f"hook {name!r} has no parameter(s) {sorted(unknown)}; has {sorted(_DEFAULTS[name])}")
        if not at_s >= 0:
            raise ValueError(f"at_s must be >= 0, got {at_s!r}")
        self._events.append(_Event(name, float(at_s), {**_DEFAULTS[name], **params}))

    # -- backend interface -------------------------------------------------------------
    def start(self) -> None:
        """Start from rest (t = 0, plant at rest, zeros queued)."""
        self._reset_state()
        self._running, self._halted = True, False

    def stop(self) -> None:
        """Stop; the plant sees zero drive until restarted."""
        self._running = False

    def recover(self) -> None:
        """Clear a halted output: zeros queued again, the clock keeps running."""
        if not self._running:
            raise BackendError("sim backend is not running; call start()")
        self._halted = False
        self._queue = [np.zeros(self.block_size) for _ in range(self.latency_blocks)]

    def exchange(self, drive_v: np.ndarray) -> AcquiredBlock:
        """Queue ``drive_v``, simulate one block of the plant, return the sensors' voltages."""
        if not self._running:
            raise BackendError("sim backend is not running; call start()")
        d = self.check_drive(drive_v)
        n = self.block_size
        t = (self._blocks_read * n + np.arange(n)) / self.sample_rate_hz
        t0, t1 = t[0], t[-1] + 1.0 / self.sample_rate_hz
        stall = [e for e in self._events
                 if e.name == "daq_stall" and e.t_s < t1 and t0 < e.t_s + e.params["duration_s"]]
        error = [e for e in self._events if e.name == "daq_error" and t0 <= e.t_s < t1]
        self._queue.append(d)
        played = self._queue.pop(0)
        if self._halted:
            played = np.zeros(n)
        if stall or error:
            cut = int(np.searchsorted(t, (stall or error)[0].t_s))
            played = played.copy()
            played[cut:] = 0.0
            self._halted = True
        samples, truth = self._simulate(t, played)
        self._blocks_read += 1
        if stall:
            raise BackendStallError(f"sim DAQ stalled at t={stall[0].t_s:.3f} s (no block within the timeout)")
        if error:
            raise BackendError(f"sim DAQ error at t={error[0].t_s:.3f} s")
        if self._halted:
            raise BackendError("sim DAQ output halted after an error; call recover()")
        ranges = tuple(float(self._active_range(c, t1)) for c in range(2))
        opens = tuple(bool(self._active(("accel_open",), t1, c)) for c in range(2))
        return AcquiredBlock(self._blocks_read * n - n, samples, ranges, opens, truth)

    def plant_response(self, t_s: np.ndarray, drive_v: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The sensors' voltages (2, n) and the truth for drive ``drive_v`` (V) played at times ``t_s`` (s).

        The plant alone, without this backend's queue and its stall and error hooks: for a
        DAQ emulator that keeps its own buffers. Successive calls must be contiguous in time.
        """
        return self._simulate(np.asarray(t_s, float), np.asarray(drive_v, float))

    def true_drive_per_g(self, f_hz: float, t_s: float = 0.0, drive_v: float = 0.3) -> float:
        """The plant's true drive per g (V/g) at f_hz for a sine of amplitude drive_v at time t_s.

        From the plant's transfer function, gain drift and gain hooks at t_s, and the cubic
        term's share of the fundamental (sim ground truth, for checking a commissioning sweep).
        """
        from scipy.signal import sosfreqz

        w = 2 * np.pi * f_hz / self.sample_rate_hz
        h = abs(sosfreqz(self._sos, worN=[w])[1][0])
        x_v = drive_v * float(self._gain_factor(np.array([t_s]))[0])
        return drive_v / (h * x_v * (1 + 0.75 * self.plant.h3_per_v2 * x_v**2))

    # -- plant -------------------------------------------------------------------------
    def _active(self, names: tuple[str, ...], t: np.ndarray | float, channel: int | None = None):
        """Per-sample mask (or bool for scalar t) of any event in ``names`` active at t."""
        mask = np.zeros(np.shape(t), bool)
        for e in self._events:
            if e.name in names and (channel is None or int(e.params.get("channel", -1)) == channel):
                mask |= np.asarray(t) >= e.t_s
        return mask

    def _gain_factor(self, t: np.ndarray) -> np.ndarray:
        p = self.plant
        g = 1.0 + p.drift_fraction * np.sin(2 * np.pi * t / p.drift_period_s + self._drift_phase)
        for e in self._events:
            if e.name in ("gain_step", "load_step", "gain_surge"):
                g = g * np.where(t >= e.t_s, 1.0 + e.params["fraction"], 1.0)
            elif e.name == "open_loop":
                g = g * np.where(t >= e.t_s, e.params["fraction"], 1.0)
        return g

    def _active_range(self, channel: int, t: np.ndarray | float):
        r = np.full(np.shape(t), self.ai_range_v)
        for e in self._events:
            if e.name == "adc_clip" and int(e.params["channel"]) == channel:
                r = np.where(np.asarray(t) >= e.t_s, e.params["range_v"], r)
        return r

    def _faraday_term(self, t: np.ndarray, played: np.ndarray, a: np.ndarray) -> np.ndarray:
        """f/2 acceleration (g) once the fundamental exceeds the (hookable) threshold."""
        p = self.plant
        n = len(t)
        rising = np.flatnonzero((played[:-1] <= 0) & (played[1:] > 0))
        target = 0.0
        f_hz = 0.0
        if len(rising) >= 2:
            f_hz = (len(rising) - 1) * self.sample_rate_hz / float(rising[-1] - rising[0])
            amp = math.sqrt(2.0) * float(np.std(a))
            factor = 1.0
            for e in self._events:
                if e.name == "faraday" and t[-1] >= e.t_s:
                    factor *= e.params["factor"]
            f_clamped = float(np.clip(f_hz, self._faraday.f_hz[0], self._faraday.f_hz[-1]))
            thr = factor * self._faraday.threshold_g(f_clamped)
            if amp > thr:
                target = p.faraday_max_g * min(1.0, (amp / thr - 1.0) / 0.05)
        dt_block = n / self.sample_rate_hz
        a0 = self._sub_amp_g
        a1 = target + (a0 - target) * math.exp(-dt_block / p.faraday_tau_s)
        self._sub_amp_g = a1
        env = np.linspace(a0, a1, n)
        ph = self._sub_phase_cycles + 0.5 * f_hz / self.sample_rate_hz * np.arange(n)
        self._sub_phase_cycles = float((self._sub_phase_cycles + 0.5 * f_hz * dt_block) % 1.0)
        return env * np.cos(2 * np.pi * ph)

    def _simulate(self, t: np.ndarray, played: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        p = self.plant
        x = np.clip(played, -p.amp_clip_v, p.amp_clip_v) * self._gain_factor(t)
        x = x + p.h2_per_v * x * x + p.h3_per_v2 * x**3
        a, self._zi = self._sosfilt(self._sos, x, zi=self._zi)
        sub = self._faraday_term(t, played, a)
        n = len(t)
        lag = p.rocking_delay_s * self.sample_rate_hz  # fraction of a sample, linear interpolation
        a_late = a - lag * np.diff(a, prepend=self._last_accel_g)
        self._last_accel_g = float(a[-1])
        out = np.empty((2, n))
        for c in range(2):
            side = -0.5 if c == 0 else 0.5
            sens = self.true_sensitivity_v_per_g[c] * p.sensor_sign[c]
            for e in self._events:
                if int(e.params.get("channel", -1)) != c:
                    continue
                if e.name == "accel_disagree":
                    sens = sens * np.where(t >= e.t_s, 1.0 + e.params["fraction"], 1.0)
                elif e.name == "accel_polarity":
                    sens = sens * np.where(t >= e.t_s, -1.0, 1.0)
            g = (a if c == 0 else a_late) * (1.0 + side * p.rocking_fraction)
            g = g + sub + p.noise_g * self._rng.standard_normal(n)
            v = sens * g + p.dc_offset_v[c]
            pickup_v = p.mains_g * p.nominal_sensitivity_v_per_g
            v = v + pickup_v * np.sin(2 * np.pi * p.mains_hz * t + self._mains_phase[c])
            dead = self._active(("accel_loss", "accel_open"), t, c)
            v = np.where(dead, 0.0, v)
            rng_v = self._active_range(c, t)
            lsb = 2.0 * self.ai_range_v / 2**p.adc_bits
            v = v + np.where(dead, 0.5 * lsb * self._rng.standard_normal(n), 0.0)
            out[c] = np.clip(np.round(v / lsb) * lsb, -rng_v, rng_v)
        return out, {"accel_g": a, "drive_v": played}
