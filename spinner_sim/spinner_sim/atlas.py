"""Sweeps of spinner pairs over many runs: the Fig. 5b mean phase and the Fig. 6h locking band, as atlases.

Axes: d/lambda and either the initial phase phi(0) (mean phase) or Delta Omega =
Omega_2 - Omega_1 (locking band), each at every drive frequency f and acceleration
gamma given (default: the base drive's). d = (d/lambda) lambda(f); Omega_1 and the
other constants stay the base's. Rows carry the columns of the paper's sweeps plus
``frequency_hz`` and ``gamma_g``, in the order f, gamma, d/lambda, then phi(0) or Delta Omega.

Work: runs sharing a geometry and a frequency (all phi(0) or Delta Omega, and all
gamma, of one d and f) form one group; with ``method_torques="map"`` (default) a task
builds the group's torque map once and integrates its runs together
(:meth:`.dynamics.SpinnerModel.simulate_ensemble`; the torques scale with gamma^2);
with ``"direct"`` every run sums the point pairs through solve_ivp (the reference), over
the force table the maps are sampled from (1e-10 of max|F|; the default 1e-7 table's
torque error of ~3e-8 alone moves some mean phases by up to ~6e-3 rad, because RK45 at
rtol 1e-3 turns any change of the right-hand side into a change of its steps).
Tasks go through :func:`.sweep.run_tasks` (local processes or a Dask cluster), and
every run is computed from the same inputs whatever the grouping, so the rows are
identical locally and on a cluster.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.phase import fold_phase

from .analysis import classify_result, pair_params, phase_series, pyplot, wavelength_mm
from .dynamics import FINE_TABLE_REL_TOL, SimResult, SpinnerModel, force_envelope
from .geometry import max_radius_mm
from .params import DEFAULT_MAP_REL_TOL, TORQUE_METHODS, Drive, SimParams
from .sweep import default_workers, run_tasks
from .wave_force import NEWTON_PER_G_MM_S2

FIG6G_D_OVER_LAMBDA = 7.9  # the spacing of Fig. 6g, marked on the locking-band atlas as in Fig. 6h
_TASKS_PER_WORKER = 4  # split groups so that each worker gets at least this many tasks
_DASK_WORKERS_GUESS = 16


def sweep_r_range_mm(spacings_mm: Sequence[float]) -> tuple[float, float]:
    """One table range covering every pair distance of a sweep over spacing (shared table)."""
    r2 = 2.0 * max_radius_mm()
    return (max(0.5, min(spacings_mm) - r2), max(spacings_mm) + r2)


def _axis(values: Sequence[float] | None, default: float, name: str) -> list[float]:
    out = [default] if values is None else [float(v) for v in values]
    if not out or not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} must hold finite values, got {values!r}")
    return out


def _run_row(kind: str, result: SimResult, run: dict[str, Any]) -> dict[str, Any]:
    """One CSV row of a finished run (the columns of the paper's sweep, then frequency_hz, gamma_g)."""
    cls = classify_result(result)
    head = {"d_over_lambda": run["d_over_lambda"], "d_mm": run["d_mm"]}
    drive = {"frequency_hz": run["frequency_hz"], "gamma_g": run["gamma_g"]}
    if kind == "mean-phase":
        return {
            **head,
            "phi0_rad": run["x"],
            "mean_phase_rad": float(fold_phase(phase_series(result).phi_smooth_rad[-1])),
            "mode": cls.mode,
            "mean_speed_rad_s": cls.mean_speed_rad_s,
            "amplitude_death": cls.mode == "amplitude-death",
            **drive,
        }
    return {**head, "delta_omega_rad_s": run["x"], "mode": cls.mode, "locked": cls.mode != "drift",
            "drift_rate_rad_s": cls.drift_rate_rad_s, **drive}


def _run_params(task: dict[str, Any], run: dict[str, Any]) -> SimParams:
    base: SimParams = task["base"]
    base = base.replace(drive=Drive(run["frequency_hz"], run["gamma_g"]))
    if task["kind"] == "mean-phase":
        return pair_params(base, run["d_mm"], (0.0, run["x"]), revolutions=task["revolutions"])
    omega1 = base.spinners[0].free_speed_rad_s
    return pair_params(base, run["d_mm"], (0.0, 0.0), (omega1, omega1 + run["x"]), revolutions=task["revolutions"])


def _group_task(task: dict[str, Any]) -> list[dict[str, Any]]:
    """The rows of a task's runs (one geometry and frequency), integrated by the task's torque method."""
    params = [_run_params(task, run) for run in task["runs"]]
    if task["method_torques"] == "map":
        first = params[0]
        model = SpinnerModel(first.replace(drive=Drive(first.drive.frequency_hz, 1.0)), r_range_mm=task["r_range_mm"],
                             torques="map", map_rel_tol=task["map_rel_tol"])
        results = model.simulate_ensemble(params)
    else:
        results = [SpinnerModel(p, r_range_mm=task["r_range_mm"], table_rel_tol=FINE_TABLE_REL_TOL).simulate()
                   for p in params]
    for run, res in zip(task["runs"], results, strict=True):
        if not res.success:
            raise ValueError(f"integration failed at d = {run['d_mm']:.6g} mm: {res.message}")
    return [_run_row(task["kind"], res, run) for res, run in zip(results, task["runs"], strict=True)]


def _sweep(
    kind: str,
    base: SimParams,
    d_over_lambda: Sequence[float],
    x_values: Sequence[float],
    revolutions: float,
    frequency_hz: Sequence[float] | None,
    gamma_g: Sequence[float] | None,
    method_torques: str,
    map_rel_tol: float,
    workers: int | None,
    scheduler_address: Any,
    progress: bool,
) -> list[dict[str, Any]]:
    if method_torques not in TORQUE_METHODS:
        raise ValueError(f"method_torques must be one of {TORQUE_METHODS}, got {method_torques!r}")
    if not (math.isfinite(revolutions) and revolutions > 0.0):
        raise ValueError(f"revolutions must be > 0, got {revolutions!r}")
    if not (math.isfinite(map_rel_tol) and map_rel_tol > 0.0):
        raise ValueError(f"map_rel_tol must be > 0, got {map_rel_tol!r}")
    freqs = _axis(frequency_hz, base.drive.frequency_hz, "frequency_hz")
    gammas = _axis(gamma_g, base.drive.gamma_g, "gamma_g")
    dls = _axis(d_over_lambda, 1.0, "d_over_lambda")
    xs = _axis(x_values, 0.0, "the second axis")
    groups: dict[tuple[float, float], list[dict[str, Any]]] = {}
    ranges: dict[float, tuple[float, float]] = {}
    n_rows = 0
    for f in freqs:
        lam = wavelength_mm(base.replace(drive=Drive(f, base.drive.gamma_g)))
        ranges[f] = sweep_r_range_mm([dl * lam for dl in dls])
        for g in gammas:
            Drive(f, g)  # validates the drive before anything runs
            for dl in dls:
                for x in xs:
                    run = {"row": n_rows, "frequency_hz": f, "gamma_g": g, "d_over_lambda": dl, "d_mm": dl * lam,
                           "x": x}
                    groups.setdefault((f, dl), []).append(run)
                    n_rows += 1
    n_workers = _DASK_WORKERS_GUESS if scheduler_address is not None else (workers or default_workers())
    chunk = 1 if method_torques == "direct" else max(1, math.ceil(n_rows / (_TASKS_PER_WORKER * n_workers)))
    tasks = []
    for (f, _dl), runs in groups.items():
        n_parts = math.ceil(len(runs) / chunk)
        size = math.ceil(len(runs) / n_parts)
        for start in range(0, len(runs), size):
            tasks.append({"kind": kind, "base": base, "runs": runs[start : start + size], "revolutions": revolutions,
                          "r_range_mm": ranges[f], "method_torques": method_torques, "map_rel_tol": map_rel_tol})
    parts = run_tasks(_group_task, tasks, workers=workers, scheduler_address=scheduler_address, progress=progress,
                      desc=kind, sizes=[len(t["runs"]) for t in tasks])
    rows: list[dict[str, Any]] = [{}] * n_rows
    for task, part in zip(tasks, parts, strict=True):
        for run, row in zip(task["runs"], part, strict=True):
            rows[run["row"]] = row
    return rows


def mean_phase_sweep(
    base: SimParams,
    d_over_lambda: Sequence[float],
    n_initial: int = 8,
    revolutions: float = 6.0,
    workers: int | None = None,
    scheduler_address: Any = None,
    progress: bool = True,
    *,
    frequency_hz: Sequence[float] | None = None,
    gamma_g: Sequence[float] | None = None,
    method_torques: str = "map",
    map_rel_tol: float = DEFAULT_MAP_REL_TOL,
    phi0_rad: Sequence[float] | None = None,
) -> list[dict[str, Any]]:
    """Mean phase (folded into [0, pi/3]) after ``revolutions`` for each d/lambda x phi(0) (Fig. 5b).

    phi(0) takes ``n_initial`` values uniformly in [0, pi/3] (or the values ``phi0_rad``);
    both spinners start at the free speed. Rows carry the mode of
    ``spinner_common.phase.classify`` (``amplitude_death`` marks stopped pairs), for
    every f in ``frequency_hz`` and gamma in ``gamma_g`` (default: the base drive).
    phi(0) = pi/3 (anti-phase, the grid's end) is an exactly symmetric state: where it
    is unstable, rounding decides when a run leaves it, so such rows may differ between
    torque methods (or machines) while neighbouring phi(0) agree.
    """
    if isinstance(n_initial, bool) or int(n_initial) != n_initial or n_initial < 1:
        raise ValueError(f"n_initial must be a positive integer, got {n_initial!r}")
    phi0 = [float(v) for v in np.linspace(0.0, math.pi / 3.0, int(n_initial))] if phi0_rad is None else phi0_rad
    return _sweep("mean-phase", base, d_over_lambda, phi0, revolutions, frequency_hz, gamma_g, method_torques,
                  map_rel_tol, workers, scheduler_address, progress)


def locking_band(
    base: SimParams,
    d_over_lambda: Sequence[float],
    delta_omega_rad_s: Sequence[float],
    revolutions: float = 20.0,
    workers: int | None = None,
    scheduler_address: Any = None,
    progress: bool = True,
    *,
    frequency_hz: Sequence[float] | None = None,
    gamma_g: Sequence[float] | None = None,
    method_torques: str = "map",
    map_rel_tol: float = DEFAULT_MAP_REL_TOL,
) -> list[dict[str, Any]]:
    """Locked or drifting after ``revolutions`` over (d/lambda, Delta Omega) (Fig. 6h).

    Omega_1 is the base free speed, Omega_2 = Omega_1 + Delta Omega, phi(0) = 0, both
    start at their free speed (paper, Fig. 6g); for every f in ``frequency_hz`` and
    gamma in ``gamma_g`` (default: the base drive).
    """
    return _sweep("locking-band", base, d_over_lambda, delta_omega_rad_s, revolutions, frequency_hz, gamma_g,
                  method_torques, map_rel_tol, workers, scheduler_address, progress)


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


def _panels(rows: Sequence[dict[str, Any]], y_key: str, value_key: str):
    """Per (f, gamma): (f, gamma, d/lambda (D,), y (Y,), values (Y, D), rows grid (Y, D))."""
    out = []
    drives = list(dict.fromkeys((r["frequency_hz"], r["gamma_g"]) for r in rows))
    for f, g in drives:
        sel = [r for r in rows if (r["frequency_hz"], r["gamma_g"]) == (f, g)]
        xs = sorted({r["d_over_lambda"] for r in sel})
        ys = sorted({r[y_key] for r in sel})
        grid = np.full((len(ys), len(xs)), np.nan)
        cells: list[list[dict[str, Any] | None]] = [[None] * len(xs) for _ in ys]
        ix = {v: i for i, v in enumerate(xs)}
        iy = {v: i for i, v in enumerate(ys)}
        for r in sel:
            grid[iy[r[y_key]], ix[r["d_over_lambda"]]] = float(r[value_key])
            cells[iy[r[y_key]]][ix[r["d_over_lambda"]]] = r
        out.append((f, g, np.array(xs), np.array(ys), grid, cells))
    return out


def _edges(v: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (a single centre gets a unit-free half-width of 5 %, or 0.5)."""
    if v.size == 1:
        half = 0.05 * abs(v[0]) or 0.5
        return np.array([v[0] - half, v[0] + half])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _figure(n_panels: int):
    plt = pyplot()
    cols = min(n_panels, 3)
    rows = math.ceil(n_panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 4.2 * rows), constrained_layout=True, squeeze=False)
    for ax in axes.ravel()[n_panels:]:
        ax.set_visible(False)
    return plt, fig, axes.ravel()


def force_envelope_n(base: SimParams, frequency_hz: float, gamma_g: float, r_mm: np.ndarray) -> np.ndarray:
    """E(r) = max over r' >= r of |F(r')| between two point sources of ``base``'s spinner at (f, gamma), N.

    The decaying envelope of the force magnitude (:func:`.dynamics.force_envelope`, exact evaluation).
    """
    r = np.asarray(r_mm, dtype=float)
    p = base.replace(drive=Drive(frequency_hz, gamma_g))
    lam = wavelength_mm(p)
    model = SpinnerModel(pair_params(p, max(float(r.max()), 2.0 * max_radius_mm() + lam)))
    grid, env = force_envelope(model, max(0.5, float(r.min())), float(r.max()) + 2.0 * lam)
    return np.interp(r, grid, env) * NEWTON_PER_G_MM_S2


def band_envelope(xs: np.ndarray, ys: np.ndarray, locked: np.ndarray, envelope: np.ndarray) -> float | None:
    """The smallest c with half-width(d) <= c E(d) over the columns whose band is closed on both sides.

    ``locked`` (Y, D) booleans over uniform Delta Omega ``ys`` x d/lambda ``xs``; ``envelope``
    (D,) the force envelope E at the columns' spacings. A column's band edges lie half a step
    outside its extreme locked Delta Omega values; None if no column qualifies.
    """
    if ys.size < 2:
        return None
    step = float(np.mean(np.diff(ys)))
    ratios = []
    for j in range(xs.size):
        col = locked[:, j]
        if col.any() and not col[0] and not col[-1] and envelope[j] > 0.0:
            ratios.append(0.5 * (ys[col].max() - ys[col].min() + step) / envelope[j])
    return max(ratios) if ratios else None


def plot_locking_band(rows: Sequence[dict[str, Any]], path: str | Path, base: SimParams | None = None) -> None:
    """Fig. 6h as an atlas: drift rate d phi/dt over (d/lambda, Delta Omega), one panel per (f, gamma).

    The locked region (white, drift rate ~0) is outlined; the force-magnitude envelope
    +-c E(d) of two point sources (:func:`force_envelope_n`, c the smallest that bounds
    every closed band) is overlaid, and d/lambda = 7.9 (Fig. 6g) dashed. ``base``
    supplies the spinner and fluid for the force (default: the reference parameters).
    """
    base = SimParams() if base is None else base
    panels = _panels(rows, "delta_omega_rad_s", "drift_rate_rad_s")
    plt, fig, axes = _figure(len(panels))
    for ax, (f, g, xs, ys, rate, cells) in zip(axes, panels, strict=False):
        lim = float(np.nanmax(np.abs(rate))) or 1.0
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), rate, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat")
        fig.colorbar(mesh, ax=ax, label="drift rate dφ/dt (rad/s)")
        locked = np.array([[c is not None and c["locked"] for c in row] for row in cells])
        if xs.size > 1 and ys.size > 1 and locked.any() and not locked.all():
            ax.contour(xs, ys, locked.astype(float), levels=[0.5], colors="k", linewidths=1.0)
        lam = wavelength_mm(base.replace(drive=Drive(f, g)))
        c = band_envelope(xs, ys, locked, force_envelope_n(base, f, g, xs * lam)) if g > 0.0 else None
        if c is not None and xs.size > 1:
            fine = np.linspace(xs[0], xs[-1], 400)
            env = c * force_envelope_n(base, f, g, fine * lam)
            ax.plot(fine, env, "k--", lw=1.0, label=f"±c max|F(r ≥ d)|, c = {c:.3g} rad/(s N)")
            ax.plot(fine, -env, "k--", lw=1.0)
            ax.set_ylim(ys[0], ys[-1])
            ax.legend(fontsize=8, loc="upper right")
        if xs[0] <= FIG6G_D_OVER_LAMBDA <= xs[-1]:
            ax.axvline(FIG6G_D_OVER_LAMBDA, color="0.4", ls=":", lw=1.2)
        ax.set_xlabel("d/λ")
        ax.set_ylabel("ΔΩ = Ω₂ − Ω₁ (rad/s)")
        ax.set_title(f"locking band, f = {f:g} Hz, γ/g = {g:g}", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_mean_phase_sweep(rows: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Fig. 5b as an atlas: mean phase over (d/lambda, phi(0)), one panel per (f, gamma).

    Colour: the folded mean phase, 0 (in-phase) to pi/3 (anti-phase); amplitude death
    in black, drift in grey.
    """
    panels = _panels(rows, "phi0_rad", "mean_phase_rad")
    plt, fig, axes = _figure(len(panels))
    for ax, (f, g, xs, ys, phase, cells) in zip(axes, panels, strict=False):
        mode = np.array([[None if c is None else c["mode"] for c in row] for row in cells], dtype=object)
        shown = np.ma.masked_where((mode == "amplitude-death") | (mode == "drift") | np.isnan(phase), phase)
        ax.set_facecolor("0.75")
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), shown, cmap="viridis", vmin=0.0, vmax=math.pi / 3.0,
                             shading="flat")
        cbar = fig.colorbar(mesh, ax=ax, label="mean phase φ̄ (rad)")
        cbar.set_ticks([0.0, math.pi / 12, math.pi / 6, math.pi / 4, math.pi / 3], labels=["0", "π/12", "π/6", "π/4",
                                                                                          "π/3"])
        dead = np.ma.masked_where(mode != "amplitude-death", np.zeros_like(phase))
        if dead.count():
            ax.pcolormesh(_edges(xs), _edges(ys), dead, cmap="gray", vmin=0.0, vmax=2.0, shading="flat")
            ax.plot([], [], "s", color="k", label="amplitude death")
        if (mode == "drift").any():
            ax.plot([], [], "s", color="0.75", label="drift")
        if dead.count() or (mode == "drift").any():
            ax.legend(fontsize=8, loc="upper right")
        ax.set_xlabel("d/λ")
        ax.set_ylabel("φ(0) (rad)")
        ax.set_title(f"mean phase, f = {f:g} Hz, γ/g = {g:g}", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
