"""Safety ceiling: gamma_max(f) = min(user ceiling, margin x Faraday threshold of the fluid at f).

The Faraday threshold table is per fluid and by frequency (it depends strongly on
viscosity, hence temperature, and on depth), read from a CSV with columns
``f_hz,gamma_faraday_g`` (extra columns ignored). The shipped default
``data/faraday_water_glycerol.csv`` is the paper's fluid, estimated by
:func:`mathieu_threshold_g` and scaled to the observed 1.3 g at 70 Hz
(RIG_NOTES); see :func:`default_table_rows`. Replace it with a measured table.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

G_M_S2 = 9.80665
DATA_DIR = Path(__file__).resolve().parent / "data"
DEFAULT_TABLE = DATA_DIR / "faraday_water_glycerol.csv"
# Paper, Appendix A (RIG_NOTES): observed Faraday threshold of the bath fluid.
OBSERVED_F_HZ, OBSERVED_GAMMA_G = 70.0, 1.3


@dataclass(frozen=True)
class Fluid:
    """Bath fluid: density kg/m^3, surface tension N/m, dynamic viscosity Pa s, depth m (paper, App. A)."""

    rho_kg_m3: float = 1149.5
    sigma_n_m: float = 0.067
    mu_pa_s: float = 0.01
    depth_m: float = 5.7e-3


def faraday_wavenumber_m(f_hz: float, fluid: Fluid) -> float:
    """k with omega(k) = pi f (the subharmonic response), omega^2 = (g k + sigma k^3 / rho) tanh(k h)."""
    from scipy.optimize import brentq  # here: scipy.optimize is slow to import, and the run's checks load this module

    w = math.pi * f_hz

    def disp(k: float) -> float:
        return (G_M_S2 * k + fluid.sigma_n_m * k**3 / fluid.rho_kg_m3) * math.tanh(k * fluid.depth_m) - w * w

    return brentq(disp, 1e-3, 1e6)


def mathieu_threshold_g(f_hz: float, fluid: Fluid = Fluid(), nu_eff_factor: float = 0.8) -> float:
    """Damped-Mathieu estimate Gamma_F = 4 nu_eff k_F omega_0 / g, nu_eff = 0.8 mu / rho (RIG_NOTES)."""
    if not f_hz > 0:
        raise ValueError(f"f_hz must be > 0, got {f_hz!r}")
    nu_eff = nu_eff_factor * fluid.mu_pa_s / fluid.rho_kg_m3
    return 4.0 * nu_eff * faraday_wavenumber_m(f_hz, fluid) * 2.0 * math.pi * f_hz / G_M_S2


def default_table_rows(f_hz: np.ndarray | None = None) -> list[tuple[float, float, float]]:
    """(f_hz, Mathieu estimate g, scaled estimate g) rows of the shipped table.

    The scaled column multiplies the Mathieu estimate by OBSERVED / estimate at 70 Hz
    (about 1.18), so it passes through the observed 1.3 g at 70 Hz.
    """
    freqs = np.arange(20.0, 201.0, 5.0) if f_hz is None else np.asarray(f_hz, float)
    scale = OBSERVED_GAMMA_G / mathieu_threshold_g(OBSERVED_F_HZ)
    return [(float(f), float(mathieu_threshold_g(f)), float(scale * mathieu_threshold_g(f))) for f in freqs]


def write_default_table(path: Path = DEFAULT_TABLE) -> None:
    """Regenerate the shipped default table file."""
    with open(path, "w", newline="") as fh:
        fh.write("# Faraday threshold, paper's water-glycerol bath (rho 1149.5, sigma 0.067, mu 0.01, h 5.7 mm).\n")
        fh.write("# gamma_mathieu_g: 4 nu_eff k_F omega_0 / g, nu_eff = 0.8 nu, omega(k_F) = omega_0 / 2.\n")
        fh.write("# gamma_faraday_g: that estimate scaled to the observed 1.3 g at 70 Hz. Not measured: verify.\n")
        w = csv.writer(fh)
        w.writerow(["f_hz", "gamma_mathieu_g", "gamma_faraday_g"])
        for row in default_table_rows():
            w.writerow([repr(x) for x in row])


class FaradayTable:
    """Threshold by frequency, interpolated linearly; frequencies outside the table are refused."""

    def __init__(self, f_hz: np.ndarray, gamma_g: np.ndarray) -> None:
        f = np.asarray(f_hz, float)
        g = np.asarray(gamma_g, float)
        if f.ndim != 1 or f.shape != g.shape or f.size < 2:
            raise ValueError("Faraday table needs >= 2 rows of (f_hz, gamma_faraday_g)")
        if np.any(np.diff(f) <= 0):
            raise ValueError("Faraday table f_hz must be strictly increasing")
        if np.any(g <= 0):
            raise ValueError("Faraday table gamma_faraday_g must be > 0")
        self.f_hz, self.gamma_g = f, g

    @classmethod
    def load(cls, path: str | Path = DEFAULT_TABLE) -> FaradayTable:
        """Read a CSV with columns f_hz and gamma_faraday_g ('#' lines are comments)."""
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
        try:
            f = np.array([float(r["f_hz"]) for r in rows])
            return cls(f, np.array([float(r["gamma_faraday_g"]) for r in rows]))
        except KeyError as exc:
            raise ValueError(f"Faraday table {path}: missing column {exc}") from None

    def threshold_g(self, f_hz: float) -> float:
        """Interpolated threshold; ValueError outside the table's frequency range."""
        if not self.f_hz[0] <= f_hz <= self.f_hz[-1]:
            raise ValueError(f"f_hz={f_hz!r} outside the Faraday table range {self.f_hz[0]}..{self.f_hz[-1]} Hz")
        return float(np.interp(f_hz, self.f_hz, self.gamma_g))


@dataclass(frozen=True)
class SafetyCeiling:
    """gamma_max(f) = min(user_ceiling_g, margin x threshold(f)).

    The time-domain trip on each block's peak is ``trip_factor x gamma_max + trip_noise_g``:
    room for harmonics (a few %) and for sensor noise peaks (about 3 sigma of 0.003-0.005 g).
    """

    table: FaradayTable
    user_ceiling_g: float = 3.0
    margin: float = 0.85
    trip_factor: float = 1.06
    trip_noise_g: float = 0.02

    def __post_init__(self) -> None:
        if not self.user_ceiling_g > 0:
            raise ValueError(f"user_ceiling_g must be > 0, got {self.user_ceiling_g!r}")
        if not 0 < self.margin <= 1:
            raise ValueError(f"margin must be in (0, 1], got {self.margin!r}")
        if not self.trip_factor >= 1:
            raise ValueError(f"trip_factor must be >= 1, got {self.trip_factor!r}")
        if not self.trip_noise_g >= 0:
            raise ValueError(f"trip_noise_g must be >= 0, got {self.trip_noise_g!r}")

    def gamma_max_g(self, f_hz: float) -> float:
        """Largest allowed set point (g, fundamental peak) at f_hz."""
        return min(self.user_ceiling_g, self.margin * self.table.threshold_g(f_hz))

    def trip_g(self, f_hz: float) -> float:
        """Time-domain peak (g, either sensor) that cuts the drive: room for harmonics and noise."""
        return self.trip_factor * self.gamma_max_g(f_hz) + self.trip_noise_g

    def check_setpoint(self, f_hz: float, gamma_g: float) -> tuple[bool, str]:
        """(accepted, reason) for a requested set point."""
        try:
            gmax = self.gamma_max_g(f_hz)
        except ValueError as exc:
            return False, str(exc)
        if gamma_g > gmax:
            return False, (
                f"gamma_g={gamma_g:.4g} above ceiling {gmax:.4g} g at {f_hz:.4g} Hz "
                f"(min(user {self.user_ceiling_g:.4g}, {self.margin:.3g} x Faraday {self.table.threshold_g(f_hz):.4g}))"
            )
        return True, "ok"
