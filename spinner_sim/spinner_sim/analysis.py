"""The paper's analyses of the model (Fig. 5a-c, 6g-h, 7f-g), each a function plus CSV/PNG writers.

Units: mm, s, rad; torques normalised by tau_p = I Omega_n / tau_nu. Phase
conventions (trailing mean over one revolution, folding into [0, pi/3], the
classification) live in ``spinner_common.phase``, shared with the lab's analysis
of recordings. Sweeps run through :func:`spinner_sim.sweep.run_tasks` (local processes or
Dask), one task per simulation, with identical results either way.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.phase import EXPERIMENT_FRAME_RATE_HZ, PhaseClass, classify, fold_phase, smooth_one_revolution

from .dynamics import SimResult, SpinnerModel, point_source_force
from .geometry import max_radius_mm, pair_centres_mm, point_mass_g
from .params import SimParams, Spinner
from .sweep import run_tasks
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
    plt = _pyplot()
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


# ----------------------------------------------------------------------------- Fig. 5b sweep
def sweep_r_range_mm(spacings_mm: Sequence[float]) -> tuple[float, float]:
    """One table range covering every pair distance of a sweep over spacing (shared table)."""
    r2 = 2.0 * max_radius_mm()
    return (max(0.5, min(spacings_mm) - r2), max(spacings_mm) + r2)


def _mean_phase_task(task: dict[str, Any]) -> dict[str, Any]:
    params = pair_params(task["base"], task["d_mm"], (0.0, task["phi0_rad"]), revolutions=task["revolutions"])
    result = SpinnerModel(params, r_range_mm=task["r_range_mm"]).simulate()
    cls = classify_result(result)
    return {
        "d_over_lambda": task["d_over_lambda"],
        "d_mm": task["d_mm"],
        "phi0_rad": task["phi0_rad"],
        "mean_phase_rad": float(fold_phase(phase_series(result).phi_smooth_rad[-1])),
        "mode": cls.mode,
        "mean_speed_rad_s": cls.mean_speed_rad_s,
        "amplitude_death": cls.mode == "amplitude-death",
    }


def _sweep_spacings(base: SimParams, d_over_lambda: Sequence[float]) -> tuple[list[float], tuple[float, float]]:
    """Spacings (mm) of the d/lambda values at the base drive, and the r range one shared table must cover."""
    lam = wavelength_mm(base)
    d_mm = [float(dl) * lam for dl in d_over_lambda]
    return d_mm, sweep_r_range_mm(d_mm)


def mean_phase_sweep(
    base: SimParams,
    d_over_lambda: Sequence[float],
    n_initial: int = 8,
    revolutions: float = 6.0,
    workers: int | None = None,
    scheduler_address: Any = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Mean phase (folded into [0, pi/3]) after ``revolutions`` for each d/lambda x phi(0) (Fig. 5b).

    phi(0) takes ``n_initial`` values uniformly in [0, pi/3]; both spinners start at
    the free speed. Rows carry the mode of ``spinner_common.phase.classify``
    (``amplitude_death`` marks stopped pairs).
    """
    d_mm, r_range = _sweep_spacings(base, d_over_lambda)
    tasks = [
        {
            "base": base,
            "d_over_lambda": float(dl),
            "d_mm": dm,
            "phi0_rad": float(p0),
            "revolutions": revolutions,
            "r_range_mm": r_range,
        }
        for dl, dm in zip(d_over_lambda, d_mm, strict=True)
        for p0 in np.linspace(0.0, math.pi / 3.0, n_initial)
    ]
    return run_tasks(
        _mean_phase_task, tasks, workers=workers, scheduler_address=scheduler_address, progress=progress,
        desc="mean-phase",
    )


# ----------------------------------------------------------------------------- Fig. 6h sweep
def _locking_task(task: dict[str, Any]) -> dict[str, Any]:
    base: SimParams = task["base"]
    omega1 = base.spinners[0].free_speed_rad_s
    params = pair_params(base, task["d_mm"], (0.0, 0.0), (omega1, omega1 + task["delta_omega_rad_s"]),
                         revolutions=task["revolutions"])
    result = SpinnerModel(params, r_range_mm=task["r_range_mm"]).simulate()
    cls = classify_result(result)
    return {
        "d_over_lambda": task["d_over_lambda"],
        "d_mm": task["d_mm"],
        "delta_omega_rad_s": task["delta_omega_rad_s"],
        "mode": cls.mode,
        "locked": cls.mode != "drift",
        "drift_rate_rad_s": cls.drift_rate_rad_s,
    }


def locking_band(
    base: SimParams,
    d_over_lambda: Sequence[float],
    delta_omega_rad_s: Sequence[float],
    revolutions: float = 20.0,
    workers: int | None = None,
    scheduler_address: Any = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Locked or drifting after ``revolutions`` over (d/lambda, Delta Omega) (Fig. 6h).

    Omega_1 is the base free speed, Omega_2 = Omega_1 + Delta Omega, phi(0) = 0, both
    start at their free speed (paper, Fig. 6g).
    """
    d_mm, r_range = _sweep_spacings(base, d_over_lambda)
    tasks = [
        {
            "base": base,
            "d_over_lambda": float(dl),
            "d_mm": dm,
            "delta_omega_rad_s": float(dw),
            "revolutions": revolutions,
            "r_range_mm": r_range,
        }
        for dl, dm in zip(d_over_lambda, d_mm, strict=True)
        for dw in delta_omega_rad_s
    ]
    return run_tasks(
        _locking_task, tasks, workers=workers, scheduler_address=scheduler_address, progress=progress,
        desc="locking-band",
    )


# ----------------------------------------------------------------------------- output
def write_rows_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Rows of a sweep as CSV, floats at full double precision (repr)."""
    if not rows:
        raise ValueError("no rows to write")
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        keys = list(rows[0])
        w.writerow(keys)
        for row in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in (row[k] for k in keys)])


def plot_mean_phase_sweep(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Mean phase versus d/lambda coloured by phi(0); amplitude death marked with crosses (Fig. 5b)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    live = [r for r in rows if not r["amplitude_death"]]
    dead = [r for r in rows if r["amplitude_death"]]
    sc = ax.scatter([r["d_over_lambda"] for r in live], [r["mean_phase_rad"] for r in live],
                    c=[r["phi0_rad"] for r in live], cmap="viridis", vmin=0.0, vmax=math.pi / 3.0, s=18)
    if dead:
        ax.scatter([r["d_over_lambda"] for r in dead], [r["mean_phase_rad"] for r in dead], marker="x",
                   color="darkred", s=30, label="amplitude death")
        ax.legend(fontsize=8)
    fig.colorbar(sc, ax=ax, label="φ(0) (rad)")
    ax.set_xlabel("d/λ")
    ax.set_ylabel("mean phase φ̄ (rad)")
    ax.set_ylim(-0.05, math.pi / 3.0 + 0.05)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_locking_band(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Locked (filled) / drifting (empty) over (d/lambda, Delta Omega) (Fig. 6h)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for locked, style in ((True, {"color": "tab:blue", "label": "phase locking"}),
                          (False, {"facecolors": "none", "edgecolors": "tab:red", "label": "phase drift"})):
        sel = [r for r in rows if r["locked"] == locked]
        if sel:
            ax.scatter([r["d_over_lambda"] for r in sel], [r["delta_omega_rad_s"] for r in sel], s=16, **style)
    ax.set_xlabel("d/λ")
    ax.set_ylabel("ΔΩ (rad/s)")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_phase_series(series: PhaseSeries, path: str | Path) -> None:
    """phi(t) (faint) and its one-revolution trailing mean (Fig. 5a style)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    ax.plot(series.t_s, series.phi_rad, color="0.7", lw=0.8, label="φ")
    ax.plot(series.t_s, series.phi_smooth_rad, color="tab:blue", label="one-revolution trailing mean")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("φ = θ₂ − θ₁ (rad)")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
