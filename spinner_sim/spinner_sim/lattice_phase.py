"""The phase model of a lattice of identical spinners, and its atlases over spacing and size (rad, s, mm).

The wave torques are sums over spinner pairs, so first-order averaging over the common rotation
(:mod:`.phase_model`) turns the N equations of motion into a generalised Kuramoto model with
pairwise coupling:

    dtheta_i/dt = Omega_i + sum_{j != i} S_a(theta_j - theta_i; d_ij)     (S_b for the pair's second spinner)

with S_a, S_b the averaged speed shifts of a pair at centre distance d_ij. The average removes the
pair axis' direction (turning the axis by alpha shifts both angles by alpha, which the mean over the
common rotation absorbs), so only the distances enter: one torque map per distinct distance. Order 2
of the pair model, used pairwise, leaves out the three-body terms of the second-order average (an
approximation, named so in the rows). Integration: classical RK4 at ``dt_s`` from angles drawn
uniformly over one period (seeded). An atlas row holds, after ``revolutions``, the mean order
parameter R = |mean_j exp(3 i theta_j)| over the last revolution and the nearest-neighbour bonds by
mode (``spinner_common.phase.classify`` of each bond's phase difference, sampled at the
experiment's 3 fps). Rows are computed by :func:`.sweep.run_tasks`: local processes or a Dask cluster.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from spinner_common.phase import EXPERIMENT_FRAME_RATE_HZ, SYMMETRY_PERIOD_RAD, classify

from .analysis import wavelength_mm
from .atlas import sweep_r_range_mm
from .lattice import KINDS, sites_mm
from .params import DEFAULT_MAP_REL_TOL, SimParams
from .phase_model import DEFAULT_ORDER, pair_phase_model
from .sweep import run_tasks

NEIGHBOUR_TOLERANCE = 1.05  # bonds: pairs at most this times the nearest distance apart (as the session analysis)
DEFAULT_DT_S = 0.5
TRIM = 1e-12
"""Harmonics whose coefficients stay below this fraction of the largest are dropped (the maps hold 1e-9)."""


@dataclass(frozen=True)
class LatticePhaseModel:
    """Pairs (P, 2) i < j, the complex coefficients (P, 2, L) of S_a, S_b (Re(c exp(3 i m phi)) summed), free speeds."""

    pairs: np.ndarray
    coef: np.ndarray
    free_speed_rad_s: np.ndarray

    def rates(self, theta: np.ndarray) -> np.ndarray:
        """dtheta/dt (N,) at angles ``theta`` (N,), rad/s."""
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        z = np.exp(3j * (theta[j] - theta[i]))
        powers = np.empty((z.size, self.coef.shape[-1]), dtype=complex)  # z^l, l = 0..L-1
        powers[:, 0] = 1.0
        for k in range(1, powers.shape[1]):
            powers[:, k] = powers[:, k - 1] * z
        s = np.einsum("pl,pkl->pk", powers, self.coef).real  # (P, 2): S_a on i, S_b on j
        n = theta.shape[0]
        return self.free_speed_rad_s + np.bincount(i, s[:, 0], n) + np.bincount(j, s[:, 1], n)


def lattice_phase_model(base: SimParams, centres_mm: np.ndarray, free_speed_rad_s: np.ndarray,
                        order: int = DEFAULT_ORDER,
                        map_rel_tol: float = DEFAULT_MAP_REL_TOL) -> LatticePhaseModel:
    """The lattice's phase model at ``base``'s drive: one pair model per distinct centre distance (to 1e-9 mm)."""
    c = np.asarray(centres_mm, dtype=float)
    i, j = np.triu_indices(len(c), 1)
    d = np.round(np.hypot(*(c[j] - c[i]).T), 9)
    distinct = sorted(set(d.tolist()))
    r_range = sweep_r_range_mm(distinct)
    models = {x: pair_phase_model(base, x, order, map_rel_tol, r_range) for x in distinct}
    size = max(m.first_cos.shape[-1] for m in models.values())
    coef = np.zeros((len(d), 2, size), dtype=complex)
    for k, x in enumerate(d):
        m = models[x]
        cos, sin = m.first_cos + m.second_cos, m.first_sin + m.second_sin
        coef[k, :, : cos.shape[-1]] = cos - 1j * sin
    kept = np.flatnonzero(np.max(np.abs(coef), axis=(0, 1)) > TRIM * np.max(np.abs(coef)))
    coef = coef[:, :, : kept.max() + 1] if kept.size else coef[:, :, :1]
    return LatticePhaseModel(np.column_stack([i, j]), coef, np.asarray(free_speed_rad_s, dtype=float))


def integrate(model: LatticePhaseModel, theta0_rad: np.ndarray, t_end_s: float, dt_s: float = DEFAULT_DT_S,
              sample_hz: float = EXPERIMENT_FRAME_RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """(t_s (T,), theta (T, N)) by classical RK4 at ``dt_s``, sampled at ``sample_hz`` (linear between steps)."""
    n_steps = max(1, math.ceil(t_end_s / dt_s))
    h = t_end_s / n_steps
    theta = np.asarray(theta0_rad, dtype=float).copy()
    path = [theta.copy()]
    for _ in range(n_steps):
        k1 = model.rates(theta)
        k2 = model.rates(theta + 0.5 * h * k1)
        k3 = model.rates(theta + 0.5 * h * k2)
        k4 = model.rates(theta + h * k3)
        theta = theta + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        path.append(theta.copy())
    steps = np.linspace(0.0, t_end_s, n_steps + 1)
    t = np.arange(0.0, t_end_s * (1 + 1e-12), 1.0 / sample_hz)
    arr = np.array(path)
    return t, np.column_stack([np.interp(t, steps, arr[:, k]) for k in range(arr.shape[1])])


def initial_state(n: int, seed: int, free_speed_rad_s: float, spread_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(free speeds (n,), angles (n,)) of an atlas point: speeds normal about ``free_speed_rad_s`` (sigma
    ``spread_rad_s``), angles uniform over one period, from ``seed``."""
    rng = np.random.default_rng(seed)
    free = free_speed_rad_s + spread_rad_s * rng.standard_normal(n)
    return free, rng.uniform(0.0, SYMMETRY_PERIOD_RAD, n)


def outcome(t_s: np.ndarray, theta_rad: np.ndarray, centres_mm: np.ndarray,
            free_speed_rad_s: float) -> tuple[float, list[str]]:
    """(mean R over the last revolution, the nearest-neighbour bonds' modes) of a lattice trajectory (T, N).

    Modes by ``spinner_common.phase.classify`` of each bond's phase difference (smoothing window one
    revolution at the free speed), bonds in (i, j) order, i < j.
    """
    omega = abs(free_speed_rad_s)
    window = max(1, round(2.0 * math.pi / omega / float(np.median(np.diff(t_s)))))
    r = float(np.mean(np.abs(np.mean(np.exp(3j * theta_rad[-window:]), axis=1))))
    i, j = np.triu_indices(len(centres_mm), 1)
    d = np.hypot(*(centres_mm[j] - centres_mm[i]).T)
    near = d <= NEIGHBOUR_TOLERANCE * d.min()
    speeds = np.abs(np.gradient(theta_rad, t_s, axis=0))
    modes = [classify(t_s, theta_rad[:, b] - theta_rad[:, a], speeds[:, [a, b]], reference_speed_rad_s=omega,
                      revolution_speed_rad_s=omega).mode for a, b in zip(i[near], j[near], strict=True)]
    return r, modes


def _lattice_row(task: dict[str, Any]) -> dict[str, Any]:
    """One atlas row: one lattice (kind, n, spacing), integrated from seeded random angles."""
    base: SimParams = task["base"]
    centres = sites_mm(task["kind"], task["n"], task["spacing_mm"])
    omega = base.spinners[0].free_speed_rad_s
    free, theta0 = initial_state(task["n"], task["seed"], omega, task["spread_rad_s"])
    model = lattice_phase_model(base, centres, free, task["order"], task["map_rel_tol"])
    t_end = task["revolutions"] * 2.0 * math.pi / abs(omega)
    t, theta = integrate(model, theta0, t_end)
    r, modes = outcome(t, theta, centres, omega)
    return {"kind": task["kind"], "n": task["n"], "d_over_lambda": task["d_over_lambda"],
            "spacing_mm": task["spacing_mm"], "order_parameter": r, "bonds": len(modes),
            "bonds_in_phase": modes.count("in-phase"), "bonds_anti_phase": modes.count("anti-phase"),
            "bonds_intermediate": modes.count("intermediate"), "bonds_drift": modes.count("drift"),
            "spread_rad_s": task["spread_rad_s"], "seed": task["seed"], "order": task["order"],
            "frequency_hz": base.drive.frequency_hz, "gamma_g": base.drive.gamma_g}


def lattice_atlas(base: SimParams, kind: str, n_values: Sequence[int], d_over_lambda: Sequence[float], *,
                  revolutions: float = 20.0, spread_rad_s: float = 0.0, seeds: Sequence[int] = (0,),
                  order: int = DEFAULT_ORDER,
                  map_rel_tol: float = DEFAULT_MAP_REL_TOL, workers: int | None = None,
                  scheduler_address: Any = None, progress: bool = True) -> list[dict[str, Any]]:
    """Rows over N x d/lambda x seed (in that order) of lattice ``kind`` at ``base``'s drive (module docstring)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if not (math.isfinite(revolutions) and revolutions > 0.0):
        raise ValueError(f"revolutions must be > 0, got {revolutions!r}")
    if not (math.isfinite(spread_rad_s) and spread_rad_s >= 0.0):
        raise ValueError(f"spread_rad_s must be >= 0, got {spread_rad_s!r}")
    lam = wavelength_mm(base)
    tasks = [{"base": base, "kind": kind, "n": int(n), "d_over_lambda": float(dl), "spacing_mm": float(dl) * lam,
              "seed": int(s), "spread_rad_s": float(spread_rad_s), "revolutions": float(revolutions),
              "order": order, "map_rel_tol": map_rel_tol}
             for n in n_values for dl in d_over_lambda for s in seeds]
    for t in tasks:
        if t["n"] < (3 if kind == "ring" else 2) or t["n"] > 100:
            raise ValueError(f"n = {t['n']} is outside [{3 if kind == 'ring' else 2}, 100] for a {kind} lattice")
        sites_mm(kind, t["n"], t["spacing_mm"])
    return run_tasks(_lattice_row, tasks, workers=workers, scheduler_address=scheduler_address, progress=progress,
                     desc=f"{kind} lattices")
