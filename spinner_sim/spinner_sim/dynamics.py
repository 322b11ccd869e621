"""Equations of motion of N spinners on fixed centres, and their integration (mm, g, s, rad).

For spinner n (MODEL_NOTES.md, "Equations of motion")::

    theta_n'' = (Omega_n - theta_n') / tau_nu + tau_n / I,
    tau_n = sum_{i in n} (x_i' F_y,i - y_i' F_x,i),

with (x_i', y_i') point i relative to spinner n's centre and F_i the sum of the
point-source forces F(r) (positive = attraction, along x_j - x_i) from every point
of every OTHER spinner. Torques are in g mm^2/s^2.

Evaluation is vectorised over all cross-spinner point pairs (numpy broadcasting
over spinner pairs x 24 x 24 points, chunked to bound memory); only pairs of
different spinners appear. The pair force comes from the kernel's ``ForceTable``
(a spline over the r range the fixed centres allow, built once per drive and
cached), or from its direct ``exact`` evaluation (``force="exact"``, the slow
baseline). With fixed centres the torques can instead come from a periodic map of
each pair geometry (``torques="map"``, :mod:`.pair_map`). Optionally spinner pairs
whose centres are farther apart than ``SimParams.cutoff_mm`` are skipped (a KD-tree
neighbour list); the neglected torque is bounded by :func:`cutoff_error_bound`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial import cKDTree

from . import fast_torques
from .fast_map import STATUS_FINISHED, integrate_rk45, map_rhs, map_torques
from .geometry import N_POINTS, max_radius_mm, point_mass_g, skeleton_mm
from .pair_map import PairMap, PairMapSet, build_pair_map
from .params import DEFAULT_MAP_REL_TOL, TORQUE_METHODS, Drive, Fluid, SimParams
from .wave_force import DEFAULT_TABLE_REL_TOL

MIN_TABLE_R_MM = 0.5  # smallest r the kernel is asked to tabulate
FINE_TABLE_REL_TOL = 1e-10  # force table behind the torque maps' samples and the sweeps' direct reference
_CHUNK_POINT_PAIRS = 1 << 20  # point pairs per vectorised block (about 8 MB per float array)


@lru_cache(maxsize=32)
def point_source_force(fluid: Fluid, drive: Drive, alpha: float, point_mass: float) -> Any:
    """The kernel's ``PointSourceForce`` for one drive (cached: building it solves the dispersion)."""
    from .wave_force import PointSourceForce

    return PointSourceForce(
        f_hz=drive.frequency_hz,
        gamma_g=drive.gamma_g,
        rho_g_mm3=fluid.rho_g_mm3,
        sigma_g_s2=fluid.sigma_g_s2,
        mu_g_mm_s=fluid.mu_g_mm_s,
        alpha=alpha,
        point_mass_g=point_mass,
        g_mm_s2=fluid.g_mm_s2,
    )


def force_table(fluid: Fluid, drive: Drive, alpha: float, point_mass: float, r_min_mm: float, r_max_mm: float,
                rel_tol: float = DEFAULT_TABLE_REL_TOL):
    """The kernel's ``ForceTable`` over [r_min_mm, r_max_mm] for one drive (error <= rel_tol x max|F|).

    F scales with gamma^2 at fixed frequency, so the table is built (and cached) once
    per frequency and range at gamma = 1 g and scaled: following the shaker's
    acceleration costs no rebuild.
    """
    unit = _unit_force_table(fluid, drive.frequency_hz, alpha, point_mass, r_min_mm, r_max_mm, rel_tol)
    return unit.scaled(drive.gamma_g**2)


@lru_cache(maxsize=32)
def _unit_force_table(fluid: Fluid, f_hz: float, alpha: float, point_mass: float, r_min_mm: float, r_max_mm: float,
                      rel_tol: float):
    return point_source_force(fluid, Drive(f_hz, 1.0), alpha, point_mass).table(r_min_mm, r_max_mm, rel_tol)


def centre_pairs(centres_mm: np.ndarray, cutoff_mm: float | None) -> np.ndarray:
    """Spinner index pairs (P, 2), a < b, with centre distance <= ``cutoff_mm`` (all if None)."""
    n = len(centres_mm)
    if cutoff_mm is None:
        a, b = np.triu_indices(n, k=1)
        return np.column_stack([a, b]).astype(np.intp)
    pairs = cKDTree(centres_mm).query_pairs(cutoff_mm, output_type="ndarray")
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.intp)
    pairs = np.sort(pairs.astype(np.intp), axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def pair_distance_range_mm(params: SimParams) -> tuple[float, float]:
    """[min, max] point-pair distance the interacting spinner pairs can reach, mm.

    Centre distance d gives r in [d - 2 R_max, d + 2 R_max] (R_max: skeleton radius).
    """
    c = np.array([s.position_mm for s in params.spinners], dtype=float)
    pairs = centre_pairs(c, params.cutoff_mm)
    if len(pairs) == 0:
        return (MIN_TABLE_R_MM, MIN_TABLE_R_MM + 1.0)
    d = np.hypot(*(c[pairs[:, 1]] - c[pairs[:, 0]]).T)
    r2 = 2.0 * max(max_radius_mm(s.design) for s in params.spinners)
    return (max(MIN_TABLE_R_MM, float(d.min()) - r2), float(d.max()) + r2)


def _table_grid(table: Any) -> tuple[float, float, np.ndarray]:
    """(grid start mm, step mm, (n, 4) rows a3..a0 of the local cubics, t in [0, 1] per step) of a ForceTable."""
    return float(table.grid_start_mm), float(table.step_mm), np.ascontiguousarray(table.coefficients)


def _complex(points_mm: np.ndarray) -> np.ndarray:
    """(K, 2) points as K complex numbers x + i y."""
    return points_mm[:, 0] + 1j * points_mm[:, 1]


@dataclass(frozen=True)
class SimResult:
    """Trajectory of N spinners: ``t_s`` (T,), ``theta_rad`` (T, N) unwrapped, ``omega_rad_s`` (T, N)."""

    t_s: np.ndarray
    theta_rad: np.ndarray
    omega_rad_s: np.ndarray
    params: SimParams
    nfev: int
    wall_s: float
    success: bool
    message: str

    @property
    def phi_rad(self) -> np.ndarray:
        """Phase difference theta_2 - theta_1 (T,), rad (needs N >= 2)."""
        if self.theta_rad.shape[1] < 2:
            raise ValueError("phi_rad needs at least two spinners")
        return self.theta_rad[:, 1] - self.theta_rad[:, 0]


class SpinnerModel:
    """The N-spinner model for one :class:`SimParams`.

    ``force="table"`` (default) uses the kernel's spline table over the r range of
    the interacting pairs (or over ``r_range_mm`` if given, so that several models,
    e.g. a sweep over spacing, share one cached table), to ``table_rel_tol`` x max|F|
    (default 1e-7); ``force="exact"`` evaluates
    the kernel's direct ``exact`` at every step (slow reference).
    ``backend="compiled"`` (default, table only) evaluates the torques with the numba
    loop of :mod:`.fast_torques`; ``"numpy"`` with the broadcast numpy expression
    (always used for ``exact``). A model reuses its work buffers: use one model per
    thread.

    ``torques="direct"`` (default) sums the point pairs at every evaluation (the
    reference); ``"map"`` evaluates each spinner pair's torques from its periodic
    Fourier map (:mod:`.pair_map`, built once per distinct pair geometry from the
    direct sum over a finer force table, to the measured error ``map_rel_tol`` x
    max|tau|), valid because the centres are fixed. With maps, RK45 runs sampled
    at ``t_eval`` go through the compiled integrator of :mod:`.fast_map` (the steps of
    solve_ivp), and :meth:`simulate_ensemble` integrates many runs at once.
    """

    def __init__(
        self,
        params: SimParams,
        force: str = "table",
        r_range_mm: tuple[float, float] | None = None,
        backend: str = "compiled",
        torques: str = "direct",
        map_rel_tol: float = DEFAULT_MAP_REL_TOL,
        table_rel_tol: float = DEFAULT_TABLE_REL_TOL,
    ) -> None:
        if force not in ("table", "exact"):
            raise ValueError(f"force must be 'table' or 'exact', got {force!r}")
        if backend not in ("compiled", "numpy"):
            raise ValueError(f"backend must be 'compiled' or 'numpy', got {backend!r}")
        if torques not in TORQUE_METHODS:
            raise ValueError(f"torques must be one of {TORQUE_METHODS}, got {torques!r}")
        if torques == "map" and force != "table":
            raise ValueError("torque maps are sampled from the force table: use force='table' with torques='map'")
        self.params = params
        self.centres_mm = np.array([s.position_mm for s in params.spinners], dtype=float)
        self.free_speed_rad_s = np.array([s.free_speed_rad_s for s in params.spinners])
        self.point_mass_g = point_mass_g(params.inertia_g_mm2, params.spinners[0].design)
        self.pairs = centre_pairs(self.centres_mm, params.cutoff_mm)
        self.kernel = point_source_force(params.fluid, params.drive, params.alpha, self.point_mass_g)
        lo, hi = pair_distance_range_mm(params)
        if r_range_mm is not None:
            if not (r_range_mm[0] <= lo and r_range_mm[1] >= hi):
                raise ValueError(f"r_range_mm {r_range_mm} does not cover the pair distances [{lo:.6g}, {hi:.6g}] mm")
            lo, hi = float(r_range_mm[0]), float(r_range_mm[1])
        self.r_range_mm = (lo, hi)
        if force == "table":
            self.force = force_table(params.fluid, params.drive, params.alpha, self.point_mass_g, lo, hi, table_rel_tol)
        else:
            self.force = self.kernel.exact
        self._pa, self._pb = self.pairs[:, 0], self.pairs[:, 1]
        c = self.centres_mm[:, 0] + 1j * self.centres_mm[:, 1]
        self._d = c[self._pb] - c[self._pa]  # (P,) complex centre offsets
        self._bodies = np.stack([_complex(skeleton_mm(s.design, s.chirality)) for s in params.spinners])
        self._chunk = max(1, _CHUNK_POINT_PAIRS // (N_POINTS * N_POINTS))
        self.backend = backend if force == "table" else "numpy"
        self._force_kind = force
        if self.backend == "compiled":
            self._d_xy = np.ascontiguousarray(np.column_stack([self._d.real, self._d.imag]))
            self._bodies_xy = np.ascontiguousarray(np.stack([self._bodies.real, self._bodies.imag], axis=-1))
            grid_start_mm, grid_step_mm, coef = _table_grid(self.force)
            self._kernel_args = (
                self._pa, self._pb, self._d_xy, self._bodies_xy, self.force.r_min_mm, self.force.r_max_mm,
                grid_start_mm, 1.0 / grid_step_mm, coef, np.empty(len(self.pairs)), np.empty(len(self.pairs)),
            )
            self._rhs_args = (
                self.free_speed_rad_s, 1.0 / params.tau_nu_s, 1.0 / params.inertia_g_mm2,
                *self._kernel_args, np.empty(params.n),
            )
        self.torque_method = torques
        self.maps: PairMapSet | None = None
        if torques == "map":
            self.maps = self._build_maps(map_rel_tol)
            size = self.maps.scratch_size
            self._map_args = (self._pa, self._pb, self.maps.geometry, self.maps.coef_re, self.maps.coef_im)
            self._map_scratch = (np.empty(params.n), np.empty(size), np.empty(size))

    def _build_maps(self, rel_tol: float) -> PairMapSet:
        """One :class:`PairMap` per distinct pair geometry (centre offset to 1e-9 mm, both skeletons)."""
        keys: dict[tuple, int] = {}
        maps: list[PairMap] = []
        geometry = np.empty(len(self.pairs), dtype=np.intp)
        for k, (a, b) in enumerate(self.pairs):
            d = self._d[k]
            key = (round(d.real, 9), round(d.imag, 9), self._bodies[a].tobytes(), self._bodies[b].tobytes())
            if key not in keys:
                keys[key] = len(maps)
                same_body = np.array_equal(self._bodies[a], self._bodies[b])
                maps.append(build_pair_map(self._pair_sampler(k), rel_tol, exchange_symmetric=same_body))
            geometry[k] = keys[key]
        return PairMapSet.stack(tuple(maps), geometry)

    def _pair_sampler(self, k: int):
        """``(theta_a (Q,), theta_b (Q,)) -> (Q, 2)`` direct torques of spinner pair k alone (map samples).

        The samples come from a force table 1000 times finer than the direct sum's
        default (FINE_TABLE_REL_TOL), so that a map's measured error is its own.
        """
        a, b = int(self._pa[k]), int(self._pb[k])
        d = self._d[k]
        p = self.params
        table = force_table(p.fluid, p.drive, p.alpha, self.point_mass_g, *self.r_range_mm, FINE_TABLE_REL_TOL)
        start, step, coef = _table_grid(table)
        bodies = np.ascontiguousarray(np.stack([self._bodies[[a, b]].real, self._bodies[[a, b]].imag], axis=-1))

        def sample(theta_a: np.ndarray, theta_b: np.ndarray) -> np.ndarray:
            out = np.empty((theta_a.size, 2))
            lo, hi = fast_torques.pair_torques_at(np.ascontiguousarray(theta_a), np.ascontiguousarray(theta_b),
                                                  d.real, d.imag, bodies, start, 1.0 / step, coef, out)
            self._check_range(lo if lo < table.r_min_mm else hi if hi > table.r_max_mm else -1.0)
            return out
        return sample

    @property
    def tau_p(self) -> np.ndarray:
        """Self-propulsion torque I Omega_n / tau_nu per spinner, g mm^2/s^2."""
        return self.params.inertia_g_mm2 * self.free_speed_rad_s / self.params.tau_nu_s

    def _pair_torques(self, rot: np.ndarray, sl: slice) -> tuple[np.ndarray, np.ndarray]:
        """Wave torques (on a, on b) of the spinner pairs ``sl``; ``rot`` = exp(i theta) (N,).

        Vectors are complex numbers x + i y; a x b = Im(conj(a) b). With u_i the points
        of a about a's centre, v_j those of b about b's, D = c_b - c_a, w_j = D + v_j,
        the point pair vector is w_j - u_i, g_ij = F(r_ij) / r_ij and
        tau_a = Im sum_ij g_ij conj(u_i) w_j,  tau_b = Im sum_ij g_ij conj(v_j) (u_i - D).
        """
        pa, pb = self._pa[sl], self._pb[sl]
        d = self._d[sl][:, None]  # (p, 1)
        u = rot[pa][:, None] * self._bodies[pa]  # (p, 24)
        v = rot[pb][:, None] * self._bodies[pb]
        w = d + v
        rel = w[:, None, :] - u[:, :, None]  # (p, 24_i, 24_j) from point i of a to point j of b
        r = np.abs(rel)
        g = np.asarray(self.force(r.ravel())).reshape(r.shape) / r
        tau_a = (np.conj(u)[:, None, :] @ (g @ w[:, :, None]))[:, 0, 0].imag
        tau_b = ((u - d)[:, None, :] @ (g @ np.conj(v)[:, :, None]))[:, 0, 0].imag
        return tau_a, tau_b

    def torques(self, theta_rad: np.ndarray) -> np.ndarray:
        """Wave torques tau_n (g mm^2/s^2) at angles ``theta_rad`` of shape (N,) or (K, N)."""
        th = np.asarray(theta_rad, dtype=float)
        if th.shape[-1] != self.params.n:
            raise ValueError(f"theta_rad must end in N = {self.params.n} angles, got shape {th.shape}")
        if th.ndim == 2:
            return np.stack([self.torques(row) for row in th])
        n = self.params.n
        if self.maps is not None:
            tau = np.empty(n)
            map_torques(np.ascontiguousarray(th), *self._map_args, 1.0, tau, *self._map_scratch[1:])
            return tau
        if self.backend == "compiled":
            return self._compiled_torques(th)
        rot = np.exp(1j * th)
        if len(self.pairs) <= self._chunk:
            tau_a, tau_b = self._pair_torques(rot, slice(None))
            if n == 2:
                return np.array([tau_a[0], tau_b[0]]) if len(self.pairs) else np.zeros(2)
            return np.bincount(self._pa, tau_a, minlength=n) + np.bincount(self._pb, tau_b, minlength=n)
        tau = np.zeros(n)
        for start in range(0, len(self.pairs), self._chunk):
            sl = slice(start, start + self._chunk)
            tau_a, tau_b = self._pair_torques(rot, sl)
            tau += np.bincount(self._pa[sl], tau_a, minlength=n)
            tau += np.bincount(self._pb[sl], tau_b, minlength=n)
        return tau

    def _compiled_torques(self, th: np.ndarray) -> np.ndarray:
        tau = np.empty(self.params.n)
        self._check_range(fast_torques.wave_torques(np.ascontiguousarray(th), *self._kernel_args, tau))
        return tau

    def _check_range(self, bad: float) -> None:
        if bad >= 0.0:
            raise ValueError(f"point-pair distance {bad!r} mm outside the force table {self.r_range_mm} mm")

    def rhs(self, t_s: float, y: np.ndarray) -> np.ndarray:
        """d/dt (theta, omega) for the state y = (theta_1..N, omega_1..N)."""
        if self.maps is not None:
            return map_rhs(y, self.free_speed_rad_s, 1.0 / self.params.tau_nu_s,
                                    1.0 / self.params.inertia_g_mm2, *self._map_args, 1.0, *self._map_scratch)
        if self.backend == "compiled":
            dy, bad = fast_torques.rhs(y, *self._rhs_args)
            self._check_range(bad)
            return dy
        n = self.params.n
        theta, omega = y[:n], y[n:]
        domega = (self.free_speed_rad_s - omega) / self.params.tau_nu_s + self.torques(theta) / (
            self.params.inertia_g_mm2
        )
        return np.concatenate([omega, domega])

    def initial_state(self) -> np.ndarray:
        """(theta(0), omega(0)) from the spinners' ``theta0_rad`` / ``omega0_rad_s``."""
        return _initial_state(self.params)

    def simulate(
        self, t_end_s: float | None = None, y0: np.ndarray | None = None, t_eval_s: np.ndarray | None = None
    ) -> SimResult:
        """Integrate from t = 0 to ``t_end_s`` (default: the integrator's).

        Samples: ``t_eval_s`` if given, else every 1/``sample_hz`` if set, else the
        solver's steps (dense output of the Dormand-Prince interpolant at t_eval).
        solve_ivp does the work, except for mapped torques with RK45 and samples: then
        the compiled transcription of the same algorithm (:mod:`.ensemble`).
        """
        opts = self.params.integrator
        t_end = opts.t_end_s if t_end_s is None else float(t_end_s)
        if not (math.isfinite(t_end) and t_end > 0.0):
            raise ValueError(f"t_end_s must be > 0, got {t_end_s!r}")
        if t_eval_s is None and opts.sample_hz is not None:
            t_eval_s = _sample_times(t_end, opts.sample_hz)
        y_init = self.initial_state() if y0 is None else np.asarray(y0, dtype=float)
        if y_init.shape != (2 * self.params.n,):
            raise ValueError(f"y0 must have shape ({2 * self.params.n},), got {y_init.shape}")
        if self._compiled_rk45(t_eval_s):
            return self._integrate_compiled([self.params], y_init[None], t_end, np.asarray(t_eval_s, dtype=float))[0]
        return self._solve_ivp(self.params, self.rhs, y_init, t_end, t_eval_s)

    def simulate_ensemble(self, runs: Sequence[SimParams]) -> list[SimResult]:
        """Integrate many runs of this model's geometry over the configured span; one result per run.

        The runs may differ from the model's parameters only in the spinners' free
        speeds, initial angles and speeds, and the drive's acceleration (the torques
        scale with gamma^2). With mapped torques and RK45 sampled at ``sample_hz``, all
        runs share the maps and go through one compiled call (each result's
        ``wall_s`` is its share of it); otherwise each run is integrated on its own.
        """
        runs = list(runs)
        key = _geometry_key(self.params)
        for i, p in enumerate(runs):
            if _geometry_key(p) != key:
                raise ValueError(f"run {i} differs from the model in more than free speeds, initial state and "
                                 "acceleration")
        opts = self.params.integrator
        t_eval = None if opts.sample_hz is None else _sample_times(opts.t_end_s, opts.sample_hz)
        if self._compiled_rk45(t_eval):
            y0 = np.array([_initial_state(p) for p in runs]).reshape(len(runs), 2 * self.params.n)
            return self._integrate_compiled(runs, y0, opts.t_end_s, t_eval)
        out = []
        for p in runs:
            if self.maps is None:
                out.append(SpinnerModel(p, force=self._force_kind, r_range_mm=self.r_range_mm,
                                        backend=self.backend).simulate())
            else:
                free = np.array([s.free_speed_rad_s for s in p.spinners])
                scale = self._torque_scale(p)
                args = (1.0 / p.tau_nu_s, 1.0 / p.inertia_g_mm2, *self._map_args, scale, *self._map_scratch)

                def rhs(_t: float, y: np.ndarray, free: np.ndarray = free, args: tuple = args) -> np.ndarray:
                    return map_rhs(y, free, *args)

                out.append(self._solve_ivp(p, rhs, _initial_state(p), opts.t_end_s, t_eval))
        return out

    def _compiled_rk45(self, t_eval_s: np.ndarray | None) -> bool:
        return self.maps is not None and self.params.integrator.method == "RK45" and t_eval_s is not None

    def _torque_scale(self, p: SimParams) -> float:
        """(gamma / gamma_model)^2: the mapped torques of run ``p``'s acceleration."""
        g0, g = self.params.drive.gamma_g, p.drive.gamma_g
        if g0 == 0.0:
            if g != 0.0:
                raise ValueError("a model built at gamma_g = 0 cannot scale its torques to another acceleration")
            return 1.0
        return (g / g0) ** 2

    def _solve_ivp(self, p: SimParams, rhs: Any, y0: np.ndarray, t_end: float, t_eval: np.ndarray | None) -> SimResult:
        opts = p.integrator
        kwargs: dict[str, Any] = {"rtol": opts.rtol, "atol": opts.atol}
        if opts.max_step_s is not None:
            kwargs["max_step"] = opts.max_step_s
        start = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, t_end), y0, method=opts.method, t_eval=t_eval, **kwargs)
        wall = time.perf_counter() - start
        n = p.n
        return SimResult(t_s=sol.t, theta_rad=sol.y[:n].T.copy(), omega_rad_s=sol.y[n:].T.copy(), params=p,
                         nfev=int(sol.nfev), wall_s=wall, success=bool(sol.success), message=str(sol.message))

    def _integrate_compiled(self, runs: list[SimParams], y0: np.ndarray, t_end: float,
                            t_eval: np.ndarray) -> list[SimResult]:
        if t_eval.ndim != 1 or np.any(np.diff(t_eval) <= 0.0) or (t_eval.size and (t_eval[0] < 0.0 or
                                                                                      t_eval[-1] > t_end)):
            raise ValueError("t_eval_s must increase strictly within [0, t_end_s]")
        opts = self.params.integrator
        free = np.array([[s.free_speed_rad_s for s in p.spinners] for p in runs]).reshape(len(runs), self.params.n)
        start = time.perf_counter()
        y, nfev, status, n_out = integrate_rk45(
            y0, free, np.array([self._torque_scale(p) for p in runs]), t_end, t_eval, rtol=opts.rtol,
            atol=opts.atol, max_step_s=opts.max_step_s, tau_nu_s=self.params.tau_nu_s,
            inertia_g_mm2=self.params.inertia_g_mm2, pairs=self.pairs, geometry=self.maps.geometry,
            coef_re=self.maps.coef_re, coef_im=self.maps.coef_im)
        wall = (time.perf_counter() - start) / max(1, len(runs))
        n = self.params.n
        out = []
        for i, p in enumerate(runs):
            ok = bool(status[i] == STATUS_FINISHED)
            k = int(n_out[i])
            out.append(SimResult(t_s=t_eval[:k].copy(), theta_rad=y[i, :k, :n].copy(), omega_rad_s=y[i, :k, n:].copy(),
                                 params=p, nfev=int(nfev[i]), wall_s=wall, success=ok,
                                 message="The solver successfully reached the end of the integration interval."
                                 if ok else "Required step size is less than spacing between numbers."))
        return out


def _initial_state(p: SimParams) -> np.ndarray:
    sp = p.spinners
    return np.array([s.theta0_rad for s in sp] + [s.initial_speed_rad_s for s in sp], dtype=float)


def _sample_times(t_end_s: float, sample_hz: float) -> np.ndarray:
    """Uniform samples from 0 to t_end_s (inclusive to rounding) at sample_hz."""
    return np.arange(0.0, t_end_s * (1.0 + 1e-12), 1.0 / sample_hz)


def _geometry_key(p: SimParams) -> SimParams:
    """``p`` with what an ensemble may vary set to fixed values (free speeds, initial state, acceleration)."""
    spinners = tuple(dataclasses.replace(s, free_speed_rad_s=0.0, theta0_rad=0.0, omega0_rad_s=None)
                     for s in p.spinners)
    return p.replace(spinners=spinners, drive=Drive(p.drive.frequency_hz, 1.0))


def simulate(params: SimParams, force: str = "table") -> SimResult:
    """Build the model for ``params`` and integrate it over the configured span."""
    return SpinnerModel(params, force=force).simulate()


@dataclass(frozen=True)
class CutoffBound:
    """Bound on the torque neglected by the distance cut-off, per spinner.

    ``torque_g_mm2_s2`` (N,): |tau_exact - tau_cut| <= this, for every configuration;
    ``relative`` (N,): the same divided by tau_p = I Omega_n / tau_nu (inf if Omega_n = 0).
    """

    cutoff_mm: float
    torque_g_mm2_s2: np.ndarray
    relative: np.ndarray
    envelope_r_mm: np.ndarray
    envelope_force: np.ndarray


def force_envelope(model: SpinnerModel, r_min_mm: float, r_max_mm: float, step_mm: float | None = None):
    """Running maximum from the right of |F(r)| on a grid over [r_min_mm, r_max_mm].

    ``envelope[k] = max_{r >= r_k} |F(r)|`` sampled at spacing ``step_mm`` (default
    lambda / 32, so the sampled maximum of each oscillation is within ~0.5 % of the
    true peak; the bound adds that margin). Uses the kernel's exact evaluation.
    """
    lam = float(model.kernel.wavelength_mm)
    step = lam / 32.0 if step_mm is None else float(step_mm)
    r = np.arange(r_min_mm, r_max_mm + step, step)
    f = np.abs(np.asarray(model.kernel.exact(r), dtype=float))
    env = np.maximum.accumulate(f[::-1])[::-1] * (1.0 + (math.pi / 32.0) ** 2)
    return r, env


def cutoff_error_bound(model: SpinnerModel) -> CutoffBound:
    """Rigorous-in-the-sampling bound on the torque the cut-off neglects.

    For a skipped spinner pair at centre distance d, each of its 24 x 24 point pairs
    is at r >= d - 2 R_max and exerts at most |F|max(r >= d - 2 R_max) with a lever
    arm <= R_max, so |delta tau_n| <= sum over skipped partners m of
    576 R_max E(d_nm - 2 R_max), E the envelope of |F| (:func:`force_envelope`). The
    envelope decays with r through radial spreading and viscous attenuation (the
    propagating root's imaginary part), which is what makes a cut-off worthwhile: at
    90 Hz / 1.6 g (propagating root k = 0.975 - 0.062 i) it falls by e every
    1 / (k_c |Im k|) = 9.2 mm, and per skipped partner the bound is about 0.017 tau_p
    at d - 2 R_max = 80 mm, 1.7e-3 tau_p at 100 mm and 7e-6 tau_p at 150 mm. The bound
    ignores all cancellation between point pairs (in tests it exceeds the actual
    error about 100-fold). Memory: an N x N distance matrix.
    """
    p = model.params
    if p.cutoff_mm is None:
        n = p.n
        return CutoffBound(math.inf, np.zeros(n), np.zeros(n), np.zeros(0), np.zeros(0))
    c = model.centres_mm
    r_max = max(max_radius_mm(s.design) for s in p.spinners)
    dist = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    skipped = dist > p.cutoff_mm
    far = float(dist[skipped].max()) if skipped.any() else p.cutoff_mm
    r_env, env = force_envelope(model, max(MIN_TABLE_R_MM, p.cutoff_mm - 2.0 * r_max), far)
    # env is non-increasing: take it at the grid point at or below r = d - 2 R_max
    idx = np.clip(np.searchsorted(r_env, dist - 2.0 * r_max, side="right") - 1, 0, len(r_env) - 1)
    e = env[idx]
    per_pair = np.where(skipped, N_POINTS * N_POINTS * r_max * e, 0.0)
    bound = per_pair.sum(axis=1)
    with np.errstate(divide="ignore"):
        rel = np.where(model.tau_p != 0.0, bound / np.abs(model.tau_p), np.inf)
    return CutoffBound(p.cutoff_mm, bound, rel, r_env, env)
