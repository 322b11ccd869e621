"""Robust rigid registration of a spinner's polar samples against its own template.

The observation's soft foreground, sampled on the polar grid about its centroid
c (``angle.polar_samples``), is modelled as the template's, rotated by delta and
seen from a centre that is off the body's by eps (image px, template frame):

    P(r, phi) = T(r, phi - delta) + eps . grad T(r, phi - delta),
    grad T . eps = (eps . e) dT/dr + (eps . e') dT/dpsi / r,
    e(psi) = (cos psi, -sin psi), e'(psi) = (-sin psi, -cos psi)   (image axes, v down),

and (delta, eps_u, eps_v) are fitted by iteratively reweighted least squares with
Tukey's biweight (c = 4.685 robust sigmas) over the template's edge band (where
the template changes; elsewhere a sample carries no information about the pose).
What is not the spinner's diffuse body (a glint on its rim, a meniscus highlight,
a magnet's shadow, a neighbour's arm, an occluder) differs from the template and
gets no weight, wherever it sits; what is left of the edge (``inlier_share``) and
the fit's own standard error (``sigma_rad``) say how much to trust the angle.
The body's centre is b = c - M(delta) eps with M(delta) the on-screen rotation.

The template is kept eight times oversampled in angle (trigonometric
interpolation of its samples), so that shifting it by any delta is a linear
interpolation with negligible error; the first trusted frames are averaged into
it (de-rotated about their fitted centres, each sample weighted by its fit
weight), which halves its noise. Once the lamp's direction is known, each
frame's edges that faced it are left out of that frame's vote, and the edges
that faced it in every frame so far (at first: the first frame's) are left out
of the fits: a glint fixed in the lab would otherwise sit in the template and
drag every later fit, and with it the body's centre (measured on the
independent renderer's 60 DN lamp glint, 36 frames: 0.044 -> 0.021 degree RMS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

OVERSAMPLE = 4
"""Angular oversampling of the template (trigonometric interpolation)."""
TUKEY_C = 4.685
"""Tukey biweight constant, in robust standard deviations (95 % efficiency for Gaussian noise)."""
BAND_GRADIENT = 0.01
"""A sample is in the edge band where the template changes by more than this per px."""
BAND_GROW = (1, 4)
"""The band grown by this many samples (radius, angle), so that it covers the edge at any nearby pose."""
ITERATIONS = 6
"""IRLS iterations per linearisation (at most two linearisations)."""
RELINEARISE_RAD = 0.002
"""The template is gathered again at the fitted rotation if it is this far from the seed (rad)."""
QUICK_REJECT = 0.005
"""The robust restart runs if the plain fit rejected more than this share of the edge ..."""
QUICK_MISFIT = 1.25
"""... or its residual sigma exceeds the usual by this factor."""
SECTORS = 24
"""Angular sectors of the robust start."""
MAX_DROPPED = 8
"""The robust start tries dropping every run of up to this many neighbouring sectors."""
STEP_TOL_RAD = 1e-4
"""Converged when the last rotation step is below this (rad, ~0.006 degrees) ..."""
STEP_TOL_PX = 3e-2
"""... and the centre step below this (px)."""
LAMP_HALF_WIDTH = math.radians(15.0)
"""Edges facing the lamp within this angle are left out of the fit (rad)."""
TEMPLATE_SPREAD_RAD = math.radians(3.0)
"""A frame joins the template only if it is turned at least this far (modulo 120 degrees) from every frame in it:
a glint or a shadow fixed in the lab then sits on a different part of the body in each frame and is outvoted
(a spinner at rest, as before the drive has ramped up, would otherwise print its glints into the template)."""
LIT_GROW = (3, 6)
"""A template frame's samples facing the lamp are left out this many samples (radius, angle) around the edge
band too: a glint's light spreads beyond the edge."""
SYMMETRY_RAD = 2.0 * math.pi / 3.0
REBUILD_AT = (2, 3, 5)
"""Frames in the template at which it is rebuilt before it is full (building costs a few ms)."""
NOISE_HISTORY = 60
NOISE_QUANTILE = 0.2
SCREEN_SIGMAS = 3.0
"""A template frame's sample farther than this many noise sigmas from the frames' median is left out."""
SIGMA_FLOOR = 0.01
"""Least robust sigma of the residuals (units of the soft foreground), against zero-noise frames."""


@dataclass(frozen=True)
class Registration:
    """A fitted pose: rotation (rad, CCW on screen), centre offset eps (px, template frame), the share of
    the edge band's samples kept (weight > 0; 1 = nothing rejected), the standard error of delta (rad),
    the robust sigma of the residuals and whether the iterations converged."""

    delta_rad: float
    eps_px: tuple[float, float]
    inlier_share: float
    sigma_rad: float
    residual_sigma: float
    converged: bool
    weights: np.ndarray
    """Fit weight of each band sample (in the order of ``PolarTemplate.band_indices``)."""
    band: tuple[np.ndarray, np.ndarray]
    """(radius index, angle index) of the band samples used."""


def on_screen_rotation(delta_rad: float) -> np.ndarray:
    """M(delta): the on-screen counter-clockwise rotation in image axes (u right, v down)."""
    c, s = math.cos(delta_rad), math.sin(delta_rad)
    return np.array([[c, s], [-s, c]])


class PolarTemplate:
    """A spinner's template on the polar grid, oversampled in angle, with its derivatives and edge band."""

    def __init__(self, polar: np.ndarray, radii_px: np.ndarray, max_frames: int):
        self.radii_px = np.asarray(radii_px, dtype=np.float64)
        self.n_phi = polar.shape[1]
        phi = np.arange(self.n_phi) * (2.0 * math.pi / self.n_phi)
        self._cos_phi, self._sin_phi = np.cos(phi), np.sin(phi)
        self._first = polar.astype(np.float32)
        self._frames: list[np.ndarray] | None = [self._first]
        self._frame_deltas = [0.0]
        self._max_frames = max(1, int(max_frames))
        self._sigmas: list[float] = []
        self.noise_sigma: float | None = None
        """The residual sigma of clean fits: the NOISE_QUANTILE of the last NOISE_HISTORY trusted ones (None
        before the first); contaminated frames, which fit worse, do not raise it."""
        self.reference_rad = 0.0
        """Rotation of the first frame against the finished template (its glints and highlights left out)."""
        self._reference_lamp: float | None = None
        self._reference_stale = False
        self.reference_known = False
        self.lamp_azimuth_rad: float | None = None
        """The lamp's direction the template was last built with (its glints are kept out of the template)."""
        self.lit: np.ndarray | None = None
        """(radii, N_PHI) True where the lamp lit the template's sample in every frame of it (left out of fits)."""
        self._mean = self._frames[0].astype(np.float64)
        self._build()

    def _build(self) -> None:
        spec = np.fft.rfft(self._mean, axis=1)
        k = np.arange(spec.shape[1])
        fine = self.n_phi * OVERSAMPLE
        self.t = np.fft.irfft(spec, n=fine, axis=1) * OVERSAMPLE
        self.t_psi = np.fft.irfft(1j * k * spec, n=fine, axis=1) * OVERSAMPLE
        self.t_r = np.gradient(self.t, axis=0)
        self._tables = [np.concatenate([a, a[:, :1]], axis=1).astype(np.float32).ravel()
                        for a in (self.t, self.t_psi, self.t_r)]
        phi = np.arange(self.n_phi) * (2.0 * math.pi / self.n_phi)
        self._cos, self._sin = np.cos(phi), np.sin(phi)
        self._inv_r = 1.0 / self.radii_px
        coarse = (np.abs(self.t_r) + np.abs(self.t_psi) / self.radii_px[:, None])[:, ::OVERSAMPLE]
        wide = _grow(coarse > BAND_GRADIENT, BAND_GROW)
        self.band = wide
        self._band_rows, self._band_cols = np.nonzero(wide)

    def band_indices(self, delta_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """(radius, angle) indices of the observation's samples in the template's band rotated by delta."""
        shift = round(delta_rad * self.n_phi / (2.0 * math.pi))
        return self._band_rows, (self._band_cols + shift) % self.n_phi

    def _linearise(self, rows: np.ndarray, cols: np.ndarray, delta_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Template values and the Jacobian (d/d delta, d/d eps_u, d/d eps_v) at the samples for rotation delta."""
        fine = self.n_phi * OVERSAMPLE
        pos = cols * float(OVERSAMPLE) - (delta_rad * fine / (2.0 * math.pi)) % fine
        pos += fine * (pos < 0)
        k0 = pos.astype(np.intp)
        f = pos - k0
        index = rows * (fine + 1) + k0  # the tables repeat their first angle at the end: no wrap-around
        t, t_psi, t_r = ((lo := np.take(a, index)) + f * (np.take(a, index + 1) - lo) for a in self._tables)
        c, s = math.cos(delta_rad), math.sin(delta_rad)
        cos = self._cos[cols] * c + self._sin[cols] * s  # cos(phi - delta)
        sin = self._sin[cols] * c - self._cos[cols] * s
        t_psi_r = t_psi * self._inv_r[rows]
        jac = np.stack([-t_psi, cos * t_r - sin * t_psi_r, -sin * t_r - cos * t_psi_r])
        return t, jac

    def register(self, polar: np.ndarray, seed_rad: float, avoid_azimuth_rad: float | None = None) -> Registration:
        """Fit (delta, eps) of the observation's polar samples, starting from rotation ``seed_rad`` and eps = 0.

        Tukey IRLS (cut: ``TUKEY_C`` times ``noise_sigma``, the residual sigma of this
        template's earlier trusted fits, or before any the frame's own robust sigma). If
        that rejects more than ``QUICK_REJECT`` of the edge or fits worse than
        ``QUICK_MISFIT`` times the usual, something sits on the body and may have dragged
        the pose: the fit restarts from a least median of squares over angular sectors
        (``SECTORS``; the linearised fit without each run of up to ``MAX_DROPPED``
        neighbouring sectors, keeping the solution whose median sector misfit is least).
        The template is gathered again at the fitted rotation if it moved by more than
        ``RELINEARISE_RAD``. ``avoid_azimuth_rad``: the lamp's direction
        (``glints.LampDirection``); edges whose outward normal is within
        ``LAMP_HALF_WIDTH`` of it are left out.
        """
        rows, cols = self.band_indices(seed_rad)
        observed = polar[rows, cols].astype(np.float64)
        t, jac = self._linearise(rows, cols, seed_rad)
        base = np.array([seed_rad, 0.0, 0.0])
        live = ((t > 0.02) & (t < 0.98)) | ((observed > 0.02) & (observed < 0.98))  # not clipped in both
        prior = np.ones_like(observed)
        if avoid_azimuth_rad is not None:
            prior[self._facing(rows, cols, seed_rad, avoid_azimuth_rad)] = 0.0
        if self.lit is not None:  # the template's own samples that no clean frame has seen
            shift = round(seed_rad * self.n_phi / (2.0 * math.pi))
            prior[self.lit[rows, (cols - shift) % self.n_phi]] = 0.0
        live &= prior > 0
        usual = self.noise_sigma
        if usual is None:
            usual = max(1.4826 * float(np.median(np.abs((observed - t)[live]))) if live.any() else 0.0, SIGMA_FLOOR)
        cut = TUKEY_C * max(usual, SIGMA_FLOOR)
        fit = _irls(observed - t, jac, np.zeros(3), cut, prior)
        sigma = _robust_sigma(fit.residual, live & (fit.weights > 0))
        share = np.count_nonzero(fit.weights) / max(np.count_nonzero(prior), 1)
        if share < 1.0 - QUICK_REJECT or sigma > QUICK_MISFIT * usual:
            start, _ = self._sector_start(observed - t, jac, cols * SECTORS // self.n_phi, live)
            fit = _irls(observed - t, jac, start, cut, prior)
        pose = base + fit.step
        if abs(fit.step[0]) >= RELINEARISE_RAD:
            t, jac = self._linearise(rows, cols, float(pose[0]))
            fit = _irls(observed - t, jac, np.array([0.0, *fit.step[1:]]), cut, prior)
            pose = np.array([pose[0], 0.0, 0.0]) + fit.step
        sigma = _robust_sigma(fit.residual, live & (fit.weights > 0))
        try:
            sigma_rad = math.sqrt(max(float(np.linalg.inv(fit.normal)[0, 0]), 0.0)) * sigma
        except np.linalg.LinAlgError:
            sigma_rad = math.inf
        share = float(np.count_nonzero(fit.weights) / max(np.count_nonzero(prior), 1))
        return Registration(float(pose[0]), (float(pose[1]), float(pose[2])), share, sigma_rad, sigma,
                            fit.converged, fit.weights, (rows, cols))

    def _facing(self, rows: np.ndarray, cols: np.ndarray, delta_rad: float, azimuth_rad: float) -> np.ndarray:
        """Band samples on edges whose outward normal (on screen, for rotation delta) faces ``azimuth_rad``."""
        fine = self.n_phi * OVERSAMPLE
        k = np.round((cols * OVERSAMPLE - delta_rad * fine / (2.0 * math.pi)) % fine).astype(np.intp) % fine
        t_r, t_psi = self.t_r[rows, k], self.t_psi[rows, k] / self.radii_px[rows]
        cos_phi, sin_phi = self._cos_phi[cols], self._sin_phi[cols]
        # grad w on screen = t_r (cos phi, sin phi) + t_psi / r (-sin phi, cos phi); the outward normal is -grad w
        nx = -(t_r * cos_phi - t_psi * sin_phi)
        ny = -(t_r * sin_phi + t_psi * cos_phi)
        norm = np.hypot(nx, ny)
        # within LAMP_HALF_WIDTH of the azimuth: the normal's component along it exceeds |n| cos(half width)
        along = nx * math.cos(azimuth_rad) + ny * math.sin(azimuth_rad)
        return (along > norm * math.cos(LAMP_HALF_WIDTH)) & (norm > BAND_GRADIENT)

    @staticmethod
    def _sector_start(residual: np.ndarray, jac: np.ndarray, sector: np.ndarray,
                      live: np.ndarray) -> tuple[np.ndarray, float]:
        """Least-median-of-squares start over sectors: (pose step, robust misfit sigma), from the live samples
        (the clipped ones, 0 or 1 in both, carry little)."""
        idx = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
        sector, jac, residual = sector[live], jac[:, live], residual[live]
        stats = np.array([np.bincount(sector, jac[i] * jac[j], SECTORS) for i, j in idx]
                         + [np.bincount(sector, jac[i] * residual, SECTORS) for i in range(3)]
                         + [np.bincount(sector, residual * residual, SECTORS),
                            np.bincount(sector, None, SECTORS).astype(float)])
        a = np.empty((SECTORS, 3, 3))
        for n, (i, j) in enumerate(idx):
            a[:, i, j] = a[:, j, i] = stats[n]
        b, ee, count = stats[6:9].T, stats[9], np.maximum(stats[10], 1.0)
        keep = ~_DROPS  # (candidates, sectors)
        a_sum = np.einsum("cs,sij->cij", keep.astype(float), a) + 1e-9 * np.eye(3)
        b_sum = keep.astype(float) @ b
        x = np.linalg.solve(a_sum, b_sum[:, :, None])[:, :, 0]
        # per-sector mean squared misfit of each candidate: (ee - 2 x.b + x.A.x) / n
        msq = (ee[None, :] - 2.0 * x @ b.T + np.einsum("ci,sij,cj->cs", x, a, x)) / count[None, :]
        score = np.median(msq, axis=1)
        best = int(np.argmin(score))
        return x[best], math.sqrt(max(float(score[best]), 0.0))

    @property
    def full(self) -> bool:
        """Whether the template has taken all the frames it takes."""
        return self._frames is None

    def accumulate(self, polar_about_body: np.ndarray | None, fit: Registration) -> None:
        """Note a trusted fit's residual sigma (``noise_sigma``: a low quantile of the last) and, until the template
        is full, add the observation (sampled about its body centre) de-rotated by its delta, if it is turned by
        ``TEMPLATE_SPREAD_RAD`` from the frames already in.

        The template is, per sample, the mean of its frames' values within ``SCREEN_SIGMAS``
        noise sigmas of their median: where a glint or a highlight sat on the body in one
        frame, the others outvote it. When the last frame is in, the
        first frame is registered against the finished template (``reference_rad``): the
        angles are then counted from the first frame's own pose, not from its glints.
        """
        self._sigmas = [*self._sigmas[-(NOISE_HISTORY - 1):], fit.residual_sigma]
        self.noise_sigma = float(np.quantile(self._sigmas, NOISE_QUANTILE))
        if self._frames is None or polar_about_body is None:
            return
        if min(abs(math.remainder(fit.delta_rad - d, SYMMETRY_RAD)) for d in self._frame_deltas) < TEMPLATE_SPREAD_RAD:
            return
        self._frame_deltas.append(fit.delta_rad)
        spec = np.fft.rfft(polar_about_body.astype(np.float64), axis=1)
        k = np.arange(spec.shape[1])
        self._frames.append(np.fft.irfft(spec * np.exp(1j * k * fit.delta_rad), n=self.n_phi, axis=1)
                            .astype(np.float32))
        count = len(self._frames)
        full = count >= self._max_frames
        if count not in REBUILD_AT and not full:
            return
        self._rebuild_from_frames()
        if full:
            self._frames = None

    def _rebuild_from_frames(self) -> None:
        """The template anew from its frames (see ``accumulate``), each frame's lamp-facing edges left out."""
        assert self._frames is not None
        count = len(self._frames)
        stack = np.stack(self._frames).astype(np.float64)
        lit = self._lit_in_frames()
        self.lit = None
        if lit is not None:  # a sample facing the lamp in a frame is left out of that frame's vote
            self.lit = np.all(lit, axis=0)
            stack[lit & ~self.lit[None]] = np.nan
        if count >= 3:  # the mean of the samples near the median (an outvoted glint is left out)
            near = np.abs(stack - np.nanmedian(stack, axis=0)) <= SCREEN_SIGMAS * self.noise_sigma
            self._mean = np.where(near, stack, 0.0).sum(axis=0) / np.maximum(near.sum(axis=0), 1)
            self._reference_stale = True
        else:
            self._mean = np.nanmean(stack, axis=0)
        self._build()

    def _lit_in_frames(self) -> np.ndarray | None:
        """(frames, radii, N_PHI) True where a template frame's sample sat on an edge facing the lamp (within
        ``LAMP_HALF_WIDTH``, grown by ``LIT_GROW``); None while no lamp is known."""
        lamp = self.lamp_azimuth_rad
        if lamp is None or self._frames is None:
            return None
        t_r, t_psi = self.t_r[:, ::OVERSAMPLE], self.t_psi[:, ::OVERSAMPLE] / self.radii_px[:, None]
        nx = -(t_r * self._cos_phi - t_psi * self._sin_phi)
        ny = -(t_r * self._sin_phi + t_psi * self._cos_phi)
        edge = np.hypot(nx, ny) > BAND_GRADIENT
        normal = np.arctan2(ny, nx)
        lit = []
        for delta in self._frame_deltas:
            facing = edge & (np.cos(normal + delta - lamp) > math.cos(LAMP_HALF_WIDTH))
            lit.append(_grow(facing, LIT_GROW))
        return np.stack(lit)

    def update_reference(self, lamp_azimuth_rad: float | None) -> None:
        """Register the first frame against the template (edges facing the lamp left out) when the template
        has changed (from 3 frames on) or the lamp's direction has (by more than 3 degrees); while the template
        takes frames, rebuild it when the lamp's direction changes so (its frames' lamp-facing edges left out)."""
        moved = _turned(lamp_azimuth_rad, self._reference_lamp)
        if self._frames is not None and _turned(lamp_azimuth_rad, self.lamp_azimuth_rad):
            self.lamp_azimuth_rad = lamp_azimuth_rad  # the frames so far voted with the lamp's glints: again
            self._rebuild_from_frames()
        if not (self._reference_stale or (moved and self.reference_known)):
            return
        self.reference_rad = self.register(self._first, 0.0, lamp_azimuth_rad).delta_rad
        self._reference_lamp = lamp_azimuth_rad
        self._reference_stale = False
        self.reference_known = True


@dataclass(frozen=True)
class _Irls:
    step: np.ndarray
    """(delta, eps_u, eps_v) relative to the linearisation point."""
    weights: np.ndarray
    residual: np.ndarray
    normal: np.ndarray
    converged: bool


def _irls(misfit: np.ndarray, jac: np.ndarray, start: np.ndarray, cut: float, prior: np.ndarray) -> _Irls:
    """Tukey IRLS of misfit = jac.T @ step + residual from ``start`` (at most ``ITERATIONS`` steps)."""
    step = np.asarray(start, dtype=np.float64).copy()
    weights, residual, normal, converged = prior, misfit, np.eye(3), False
    for _ in range(ITERATIONS):
        residual = misfit - step @ jac
        u = residual / cut
        weights = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0) * prior
        wj = jac * weights
        normal = wj @ jac.T
        try:
            delta = np.linalg.solve(normal, wj @ residual)
        except np.linalg.LinAlgError:
            break
        step += delta
        if abs(delta[0]) < STEP_TOL_RAD and np.abs(delta[1:]).max() < STEP_TOL_PX:
            converged = True
            break
    return _Irls(step, weights, residual, normal, converged)


def _turned(azimuth_rad: float | None, last_rad: float | None) -> bool:
    """Whether a lamp direction differs from the last one used: known now and not then, or turned by > 3 deg."""
    if azimuth_rad is None or last_rad is None:
        return (azimuth_rad is None) != (last_rad is None)
    return abs(math.remainder(azimuth_rad - last_rad, 2 * math.pi)) > math.radians(3)


def _grow(mask: np.ndarray, by: tuple[int, int]) -> np.ndarray:
    """A (radius, angle) mask grown by ``by`` samples in radius, then in angle (periodic)."""
    grown = mask.copy()
    for d in range(1, by[0] + 1):
        grown[d:] |= mask[:-d]
        grown[:-d] |= mask[d:]
    wide = grown.copy()
    for d in range(1, by[1] + 1):
        wide |= np.roll(grown, d, axis=1) | np.roll(grown, -d, axis=1)
    return wide


def _robust_sigma(residual: np.ndarray, keep: np.ndarray) -> float:
    """1.4826 median |residual| over ``keep`` (the live, kept samples), at least SIGMA_FLOOR."""
    return max(1.4826 * float(np.median(np.abs(residual[keep]))) if keep.any() else math.inf, SIGMA_FLOOR)


def _drop_patterns() -> np.ndarray:
    """Sectors left out by each candidate start: none, then every run of 1..MAX_DROPPED neighbours."""
    drops = [np.zeros(SECTORS, bool)]
    for width in range(1, MAX_DROPPED + 1):
        for first in range(SECTORS):
            d = np.zeros(SECTORS, bool)
            d[(first + np.arange(width)) % SECTORS] = True
            drops.append(d)
    return np.array(drops)


_DROPS = _drop_patterns()
