"""Feed-forward map: drive amplitude per g of acceleration (V/g) by frequency, and the sweep that measures it.

The map is stored as CSV ``f_hz,drive_per_g_v_per_g`` and interpolated linearly
in log(V/g) between rows; frequencies outside the measured range are refused.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from shaker_bridge.backends.base import ShakerBackend
from shaker_bridge.estimator import SensorCalibration, combine, fit_harmonics, window_samples
from shaker_bridge.synthesis import DriveSynthesizer

DEFAULT_SIM_MAP = Path(__file__).resolve().parent / "data" / "drive_map_sim.csv"


class DriveMap:
    """Drive per g (V/g) against frequency (Hz)."""

    def __init__(self, f_hz: np.ndarray, drive_per_g_v_per_g: np.ndarray) -> None:
        f = np.atleast_1d(np.asarray(f_hz, float))
        d = np.atleast_1d(np.asarray(drive_per_g_v_per_g, float))
        if f.ndim != 1 or f.shape != d.shape or f.size < 1:
            raise ValueError("drive map needs matching 1-D f_hz and drive_per_g_v_per_g")
        if np.any(np.diff(f) <= 0):
            raise ValueError("drive map f_hz must be strictly increasing")
        if np.any(~(d > 0)):
            raise ValueError("drive map drive_per_g_v_per_g must be > 0")
        self.f_hz, self.drive_per_g = f, d

    def covers(self, f_hz: float) -> bool:
        """True if f_hz lies within the measured range."""
        return bool(self.f_hz[0] <= f_hz <= self.f_hz[-1])

    def __call__(self, f_hz: float) -> float:
        """Drive per g at f_hz (V/g)."""
        if not self.covers(f_hz):
            raise ValueError(f"f_hz={f_hz!r} outside the drive map range {self.f_hz[0]}..{self.f_hz[-1]} Hz")
        return float(np.exp(np.interp(f_hz, self.f_hz, np.log(self.drive_per_g))))

    def save(self, path: str | Path, comment: str = "") -> None:
        """Write the CSV (full precision), with optional '#' comment lines first."""
        with open(path, "w", newline="") as fh:
            for line in filter(None, comment.splitlines()):
                fh.write(f"# {line}\n")
            w = csv.writer(fh)
            w.writerow(["f_hz", "drive_per_g_v_per_g"])
            for f, d in zip(self.f_hz, self.drive_per_g, strict=True):
                w.writerow([repr(float(f)), repr(float(d))])

    @classmethod
    def load(cls, path: str | Path) -> DriveMap:
        """Read a CSV written by :meth:`save` ('#' lines are comments)."""
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
        try:
            f = np.array([float(r["f_hz"]) for r in rows])
            return cls(f, np.array([float(r["drive_per_g_v_per_g"]) for r in rows]))
        except KeyError as exc:
            raise ValueError(f"drive map {path}: missing column {exc}") from None


def commission_sweep(
    backend: ShakerBackend,
    f_hz: list[float] | np.ndarray,
    calibration: SensorCalibration,
    drive_v: float = 0.3,
    ramp_s: float = 0.5,
    settle_s: float = 0.5,
) -> DriveMap:
    """Measure the drive-per-g map at a low, fixed drive amplitude.

    For each frequency (ascending), the drive rises smoothly to ``drive_v`` (first
    point, over one block, then ``ramp_s`` of waiting) or switches frequency
    phase-continuously, waits ``settle_s``, then fits the calibrated phasor mean over
    a whole-cycle window. The backend must be started; it is left running with the
    drive back at zero.
    """
    freqs = np.sort(np.asarray(f_hz, float))
    if not 0 < drive_v <= backend.drive_limit_v:
        raise ValueError(f"drive_v must be in (0, {backend.drive_limit_v}], got {drive_v!r}")
    synth = DriveSynthesizer(backend.sample_rate_hz)
    n, lead = backend.block_size, backend.latency_blocks
    out = []
    for i, f in enumerate(freqs):
        wait_s = settle_s + (ramp_s if i == 0 else 0.0)
        w = window_samples(backend.sample_rate_hz, f)
        nblk = int(np.ceil(w / n)) + 1
        phases, inputs = [], []
        for _ in range(int(np.ceil(wait_s / backend.block_s)) + nblk + lead):
            db = synth.next_block(n, f, drive_v)
            phases.append(db.phase_cycles)
            inputs.append(backend.exchange(db.drive_v).samples_v)
        x = calibration.to_g(np.concatenate(inputs[-nblk:], axis=1))[:, -w:]
        ph = np.concatenate(phases[-nblk - lead: len(phases) - lead])[-w:]
        out.append(drive_v / combine(fit_harmonics(x, ph)).gamma_g)
    for _ in range(int(np.ceil(ramp_s / backend.block_s)) + lead):
        backend.exchange(synth.next_block(n, freqs[-1], 0.0).drive_v)
    return DriveMap(freqs, np.array(out))


def write_default_sim_map(path: Path = DEFAULT_SIM_MAP, seed: int = 0) -> DriveMap:
    """Commission the default sim rig (20..200 Hz every 5 Hz, 0.3 V) and store the map."""
    from shaker_bridge.backends.sim import SimBackend

    rig = SimBackend(seed=seed)
    rig.start()
    dmap = commission_sweep(rig, np.arange(20.0, 201.0, 5.0), rig.true_calibration())
    dmap.save(path, f"Drive per g of the default sim rig (seed {seed}), measured by commission_sweep at 0.3 V.\n"
                    "Regenerate: python -c 'from shaker_bridge.drive_map import write_default_sim_map as w; w()'")
    return dmap
