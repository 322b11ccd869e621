"""The paper's analyses of single model runs (Fig. 5a, 5c, 6g, 7f-g), each a function plus CSV/PNG writers.

Units: mm, s, rad; torques normalised by tau_p = I Omega_n / tau_nu. Phase
conventions (trailing mean over one revolution, folding into [0, pi/3], the
classification) live in ``spinner_common.phase``, shared with the lab's analysis
of recordings. The sweeps over many runs (Fig. 5b, 6h and their atlases) are in :mod:`.atlas`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from spinner_common.phase import EXPERIMENT_FRAME_RATE_HZ, PhaseClass, classify, smooth_one_revolution

from .dynamics import SimResult, SpinnerModel, point_source_force
from .geometry import pair_centres_mm, point_mass_g
from .params import SimParams, Spinner
from .wave_force import NEWTON_PER_G_MM_S2

FPS = EXPERIMENT_FRAME_RATE_HZ  # analyses sample the model at the experiment's frame rate


def force_profile_n(params: SimParams, r_mm: np.ndarray) -> np.ndarray:
    """Pair force (N, positive = attraction) between two point sources of ``params``' spinner.

    Each source has the point mass I / sum r_i^2; the drive and fluid are ``params``';
    evaluated with the kernel's exact (direct) evaluation (Fig. 4d-e).
    """
    m = point_mass_g(params.inertia_g_mm2, params.spinners[0].design)
    kernel = point_source_force(params.fluid, params.drive, params.alpha, m)
    return np.asarray(kernel.exact(np.asarray(r_mm, dtype=float)), dtype=float) * NEWTON_PER_G_MM_S2


def wavelength_mm(params: SimParams) -> float:
    """Capillary wavelength lambda = 2 pi / k_c of the drive, mm."""
    m = point_mass_g(params.inertia_g_mm2, params.spinners[0].design)
    return float(point_source_force(params.fluid, params.drive, params.alpha, m).wavelength_mm)


def pair_params(
    base: SimParams,
    spacing_mm: float,
    theta0_rad: tuple[float, float] = (0.0, 0.0),
    free_speed_rad_s: tuple[float, float] | None = None,
    revolutions: float | None = None,
) -> SimParams:
    """Two spinners of ``base``'s first design/chirality at ``spacing_mm`` on the x axis.

    Free speeds default to ``base``'s first spinner's; both start at their free speed.
    ``revolutions`` sets t_end to that many revolutions at the first free speed.
    """
    s0 = base.spinners[0]
    speeds = free_speed_rad_s or (s0.free_speed_rad_s, s0.free_speed_rad_s)
    c = pair_centres_mm(spacing_mm)
    spinners = tuple(
        Spinner(tuple(c[k]), s0.design, s0.chirality, float(speeds[k]), float(theta0_rad[k]), None) for k in (0, 1)
    )
    integ = base.integrator
    if revolutions is not None:
        integ = dataclasses.replace(integ, t_end_s=revolutions * 2.0 * math.pi / abs(speeds[0]))
    return base.replace(spinners=spinners, integrator=dataclasses.replace(integ, sample_hz=FPS))


@dataclass(frozen=True)
class PhaseSeries:
    """phi(t) = theta_2 - theta_1 and its one-revolution trailing mean, sampled uniformly."""

    t_s: np.ndarray
    phi_rad: np.ndarray
    phi_smooth_rad: np.ndarray


def phase_series(result: SimResult, speed_rad_s: float | None = None) -> PhaseSeries:
    """Phase difference of spinners 1 and 2 and its trailing mean over one revolution.

    The window is one revolution at ``speed_rad_s`` (default: spinner 1's free speed).
    ``result`` must be sampled uniformly (``integrator.sample_hz``).
    """
    speed = result.params.spinners[0].free_speed_rad_s if speed_rad_s is None else speed_rad_s
    phi = result.phi_rad
    return PhaseSeries(result.t_s, phi, smooth_one_revolution(result.t_s, phi, speed))


def write_phase_series_csv(series: PhaseSeries, path: str | Path) -> None:
    """Columns t_s, phi_rad, phi_smooth_rad at full double precision."""
    table = np.column_stack([series.t_s, series.phi_rad, series.phi_smooth_rad])
    np.savetxt(path, table, delimiter=",", header="t_s,phi_rad,phi_smooth_rad", comments="", fmt="%.17g")


def classify_result(result: SimResult) -> PhaseClass:
    """``spinner_common.phase.classify`` of a pair run.

    Smoothing window: one revolution at spinner 1's free speed; amplitude death: the
    mean |speed| over the last such revolution below 0.1 x the free speed.
    """
    free = abs(result.params.spinners[0].free_speed_rad_s)
    return classify(
        result.t_s,
        result.phi_rad,
        result.omega_rad_s[:, :2],
        reference_speed_rad_s=free,
        revolution_speed_rad_s=free,
        death_window_s=2.0 * math.pi / free,
    )


# ----------------------------------------------------------------------------- torque maps
@dataclass(frozen=True)
class TorqueMap:
    """tau_2 - tau_1 and tau_1 + tau_2 over phi at fixed theta_1, in units of tau_p (Fig. 5c, 7f-g)."""

    d_over_lambda: np.ndarray  # (D,)
    phi_rad: np.ndarray  # (K,)
    difference: np.ndarray  # (D, K)
    total: np.ndarray  # (D, K)
    theta1_rad: float


def torque_map(
    base: SimParams,
    d_over_lambda: Sequence[float],
    n_phi: int = 121,
    phi_max_rad: float = math.pi / 3.0,
    theta1_rad: float = math.pi / 6.0,
) -> TorqueMap:
    """Wave torques of a pair at spacing d = (d/lambda) lambda, theta_1 fixed, theta_2 = theta_1 + phi."""
    if n_phi < 2:
        raise ValueError(f"n_phi must be >= 2, got {n_phi!r}")
    lam = wavelength_mm(base)
    phi = np.linspace(0.0, phi_max_rad, n_phi)
    diff = np.empty((len(d_over_lambda), n_phi))
    total = np.empty_like(diff)
    for k, dl in enumerate(d_over_lambda):
        model = SpinnerModel(pair_params(base, float(dl) * lam))
        tau = model.torques(np.column_stack([np.full(n_phi, theta1_rad), theta1_rad + phi]))
        tau_p = float(model.tau_p[0])
        diff[k] = (tau[:, 1] - tau[:, 0]) / tau_p
        total[k] = (tau[:, 0] + tau[:, 1]) / tau_p
    return TorqueMap(np.asarray(d_over_lambda, dtype=float), phi, diff, total, theta1_rad)


def write_torque_map_csv(tm: TorqueMap, path: str | Path) -> None:
    """Columns d_over_lambda, phi_rad, dtau_over_tau_p, sumtau_over_tau_p (one row per point)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["d_over_lambda", "phi_rad", "dtau_over_tau_p", "sumtau_over_tau_p"])
        for k, dl in enumerate(tm.d_over_lambda):
            for j, ph in enumerate(tm.phi_rad):
                values = (dl, ph, tm.difference[k, j], tm.total[k, j])
                w.writerow([repr(float(v)) for v in values])


def plot_torque_map(tm: TorqueMap, path: str | Path) -> None:
    """Two panels: (tau_2 - tau_1)/tau_p and (tau_1 + tau_2)/tau_p versus phi, one curve per d/lambda."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for k, dl in enumerate(tm.d_over_lambda):
        axes[0].plot(tm.phi_rad, tm.difference[k], label=f"d/λ = {dl:g}")
        axes[1].plot(tm.phi_rad, tm.total[k], label=f"d/λ = {dl:g}")
    for ax, name in zip(axes, ["(τ₂ − τ₁)/τ_p", "(τ₁ + τ₂)/τ_p"], strict=True):
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("φ (rad)")
        ax.set_ylabel(name)
        ax.legend(fontsize=8)
    fig.suptitle(f"wave torques at θ₁ = {tm.theta1_rad:.4g} rad")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_phase_series(series: PhaseSeries, path: str | Path) -> None:
    """phi(t) (faint) and its one-revolution trailing mean (Fig. 5a style)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    ax.plot(series.t_s, series.phi_rad, color="0.7", lw=0.8, label="φ")
    ax.plot(series.t_s, series.phi_smooth_rad, color="tab:blue", label="one-revolution trailing mean")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("φ = θ₂ − θ₁ (rad)")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
