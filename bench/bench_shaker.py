"""Benchmark of the shaker controller against the simulated plant, with a lab-script baseline in the same run.

    .venv/bin/python bench/bench_shaker.py [--seed 0] [--f-hz 90] [--gamma-g 1.6]

Measures, for ShakerController and for a baseline (per-cycle (max - min)/2 of the
low-passed sensor mean, positional PI(D) once per block, no fault handling):

- steady state: |gamma_true - set| / set while holding (mean, 2 sigma, 95th percentile);
- settling: |error| 2 s after the set-point ramp ends, and overshoot over the run;
- disturbance: time for a +2 % plant-gain step to be corrected to within 0.2 %;
- fault reaction: time from each injected fault until the played drive stays below
  1 % of its pre-fault amplitude (baseline: it has no fault handling);
- speed: simulated seconds per wall-clock and per CPU second (includes the bench's own
  truth evaluation).

gamma_true is evaluated the same way for both: the fundamental of the plant's true
acceleration at the sensors' mean, fitted per block (DC + harmonics 1..5).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shaker_bridge"))

from shaker_bridge.backends.base import BackendError
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.controller import ControllerConfig, ShakerController
from shaker_bridge.drive_map import commission_sweep
from shaker_bridge.estimator import SensorCalibration, fit_harmonics
from shaker_bridge.ramps import SetpointRamp
from shaker_bridge.safety import FaradayTable, SafetyCeiling
from shaker_bridge.synthesis import DriveSynthesizer

FAULTS = ("accel_loss", "accel_disagree", "adc_clip", "gain_surge", "open_loop", "daq_stall")


class BaselinePID:
    """What simple lab scripts do: per-cycle (max - min)/2 after a low-pass, positional PID per block."""

    def __init__(self, backend: SimBackend, calibration: SensorCalibration, f_hz: float, gamma_g: float,
                 ramp_g_s: float, kp_v_per_g: float = 0.2, ki_v_per_g_s: float = 2.0, kd_v_s_per_g: float = 0.0):
        self.b, self.cal, self.f_hz = backend, calibration, f_hz
        self.ramp = SetpointRamp(ramp_g_s)
        self.ramp.set_target(gamma_g)
        self.kp, self.ki, self.kd = kp_v_per_g, ki_v_per_g_s, kd_v_s_per_g
        self.synth = DriveSynthesizer(backend.sample_rate_hz)
        self.sos = signal.butter(2, 3.0 * f_hz, fs=backend.sample_rate_hz, output="sos")
        self.zi = np.zeros((self.sos.shape[0], 2))
        self.integral = 0.0
        self.prev_err = 0.0
        self.amp_v = 0.0
        self.last_block = None

    def heartbeat(self) -> None:
        """The lab scripts have no watchdog."""

    def step(self) -> None:
        b = self.b
        try:
            self.last_block = b.exchange(self.synth.next_block(b.block_size, self.f_hz, self.amp_v).drive_v)
        except BackendError:
            self.last_block = None
            return
        x, self.zi = signal.sosfilt(self.sos, self.cal.to_g(self.last_block.samples_v).mean(axis=0), zi=self.zi)
        per = b.sample_rate_hz / self.f_hz
        cycles = int(len(x) // per)
        amps = [(np.max(c) - np.min(c)) / 2 for c in
                (x[round(k * per): round((k + 1) * per)] for k in range(cycles))]
        meas = float(np.mean(amps))
        r = self.ramp.advance(b.block_s)
        err = r - meas
        dt = b.block_s
        new_integral = self.integral + err * dt
        u = self.kp * err + self.ki * new_integral + self.kd * (err - self.prev_err) / dt
        if 0.0 <= u <= b.drive_limit_v:
            self.integral = new_integral  # clamp anti-windup
        self.prev_err = err
        self.amp_v = float(np.clip(u, 0.0, b.drive_limit_v))


def true_gamma(block, f_hz: float, fs: float) -> float:
    """Fundamental amplitude of the true platform acceleration over one block."""
    if block is None:
        return math.nan
    t = (block.start_sample + np.arange(block.samples_v.shape[1])) / fs
    return fit_harmonics(block.truth["accel_g"][None, :], (f_hz * t) % 2.0)[0].gamma_g


def run(make, backend: SimBackend, duration_s: float, f_hz: float, with_heartbeat: bool):
    """Step a controller; returns (t_s, gamma_true per block, played drive per block, ramp-done time)."""
    ctl = make(backend)
    ts, gt, played = [], [], []
    t_ramp_done = math.nan
    for _ in range(round(duration_s / backend.block_s)):
        if with_heartbeat:
            ctl.heartbeat()
        ctl.step()
        blk = ctl.last_block
        end = round(backend.time_s * backend.sample_rate_hz)
        fresh = blk is not None and blk.start_sample + backend.block_size == end
        ts.append(backend.time_s)
        gt.append(true_gamma(blk, f_hz, backend.sample_rate_hz) if fresh else math.nan)
        played.append(blk.truth["drive_v"] if fresh else np.zeros(backend.block_size))
        ramp = ctl._ramp if isinstance(ctl, ShakerController) else ctl.ramp
        if math.isnan(t_ramp_done) and ramp.done and ramp.target_g > 0:
            t_ramp_done = backend.time_s
    return np.array(ts), np.array(gt), played, t_ramp_done


def reaction_time(ts, played, t_fault: float, block_s: float, fs: float) -> float:
    """Seconds from t_fault until the played drive stays below 1 % of its pre-fault amplitude."""
    u = np.concatenate(played)
    t = np.arange(u.size) / fs
    a0 = np.max(np.abs(u[(t >= t_fault - 0.1) & (t < t_fault)]))
    above = np.flatnonzero((np.abs(u) >= 0.01 * a0) & (t >= t_fault))
    if above.size and t[above[-1]] >= t[-1] - 2 * block_s:
        return math.inf
    return (t[above[-1]] - t_fault) if above.size else 0.0


def recovery_time(ts, gt, set_g, t_step, tol=0.002) -> float:
    """Time after t_step until |gamma/set - 1| stays within tol."""
    err = np.abs(gt / set_g - 1.0)
    after = ts >= t_step
    bad = np.flatnonzero(after & ~(err <= tol))
    return (ts[bad[-1]] - t_step + (ts[1] - ts[0])) if bad.size else 0.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--f-hz", type=float, default=90.0)
    ap.add_argument("--gamma-g", type=float, default=1.6)
    a = ap.parse_args()
    f, g, seed = a.f_hz, a.gamma_g, a.seed

    rig = SimBackend(seed=seed)
    rig.start()
    dmap = commission_sweep(rig, np.arange(max(20.0, f - 20), f + 21, 10.0), rig.true_calibration())
    cal = rig.true_calibration()

    def ours(backend, ramp_g_s=0.2):
        def make(b):
            cfg = ControllerConfig(calibration=cal, drive_map=dmap, ceiling=SafetyCeiling(FaradayTable.load()),
                                   ramp_g_s=ramp_g_s)
            c = ShakerController(b, cfg)
            c.start()
            assert c.set_drive(f, g)[0]
            return c
        return make

    def baseline(backend, ramp_g_s=0.2):
        def make(b):
            b.start()
            return BaselinePID(b, cal, f, g, ramp_g_s)
        return make

    t_step, duration = 40.0, 55.0
    results = {}
    for name, factory in (("controller", ours), ("baseline", baseline)):
        b = SimBackend(seed=seed)
        b.inject("gain_step", t_step)
        t0, c0 = time.perf_counter(), time.process_time()
        ts, gt, _, t_rd = run(factory(b), b, duration, f, True)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        err = gt / g - 1.0
        steady = err[(ts >= t_rd + 3.0) & (ts < t_step)]
        settle = err[(ts >= t_rd + 2.0) & (ts < t_rd + 5.0)]
        results[name] = {
            "ramp_end_s": t_rd,
            "steady_mean_pct": 100 * float(np.mean(steady)),
            "steady_2sigma_pct": 200 * float(np.std(steady)),
            "steady_p95_abs_pct": 100 * float(np.percentile(np.abs(steady), 95)),
            "settle_max_abs_pct_2s_after_ramp": 100 * float(np.max(np.abs(settle))),
            "overshoot_pct": 100 * float(np.nanmax(err[ts < t_step])),
            "gain_step_recovery_s": recovery_time(ts, gt, g, t_step),
            "speed_x_realtime_wall": duration / wall,
            "speed_x_realtime_cpu": duration / cpu,
        }
        for fault in FAULTS:
            b = SimBackend(seed=seed)
            t_fault = 4.0 + 0.0237
            b.inject(fault, t_fault)
            ts, _, played, _ = run(factory(b, ramp_g_s=1.0), b, 5.0, f, True)
            results[name][f"fault_{fault}_s"] = reaction_time(ts, played, t_fault, b.block_s, b.sample_rate_hz)

    print(f"shaker bench: sim plant seed {seed}, {f:g} Hz, {g:g} g, 10 kHz, 0.05 s blocks")
    print(f"{'figure':42s} {'controller':>12s} {'baseline':>12s} {'target':>10s}")
    targets = {"steady_p95_abs_pct": "<= 0.1", "steady_2sigma_pct": "<= 0.1",
               "settle_max_abs_pct_2s_after_ramp": "<= 0.2", "overshoot_pct": "<= 0.2",
               "gain_step_recovery_s": "<= 1"}
    for key in results["controller"]:
        tgt = targets.get(key, "<= 0.2" if key.startswith("fault_") else "")
        c, bl = results["controller"][key], results["baseline"][key]
        print(f"{key:42s} {c:12.4g} {bl:12.4g} {tgt:>10s}")
    c, bl = results["controller"], results["baseline"]
    print(f"ratio baseline/controller: steady p95 {bl['steady_p95_abs_pct'] / c['steady_p95_abs_pct']:.3g}, "
          f"gain-step recovery {bl['gain_step_recovery_s'] / max(c['gain_step_recovery_s'], 1e-9):.3g}")
    print("note: daq_stall is stopped by the DAQ itself (no regeneration, halt on underflow) for both;"
          " inf = the drive never went below 1 % (the baseline has no fault handling)")
    worst = max(v for k, v in c.items() if k.startswith("fault_"))
    print(f"controller worst fault reaction {worst:.3f} s; steady p95 {c['steady_p95_abs_pct']:.4f} %; "
          f"baseline steady p95 {bl['steady_p95_abs_pct']:.4f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
