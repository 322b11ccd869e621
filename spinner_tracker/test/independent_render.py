"""A second renderer of spinner frames, written apart from ``spinner_sim.render``: the tracker's claims must
hold on frames it was not tuned to.

Only the CAD outlines are shared (read here straight from the CSV files spinner_sim ships); everything
else is this module's own model:

- rasterisation: the signed distance of every pixel centre to the outline polygon (exact, per segment),
  turned into an edge profile by the error function: a Gaussian point spread of ``blur_px`` combined
  with the pixel's box (variance 1/12 px^2), with no supersampling and no separate blur pass;
- illumination: a linear gradient across the frame (``gradient``: the relative change from one side to
  the other along ``gradient_azimuth_rad``) times a quadratic vignette; the body is slightly domed
  (``dome``: darker towards its tips);
- noise: shot noise (variance ``shot_dn_per_dn`` per DN of signal) plus read noise ``noise_dn``,
  a per-row offset (``row_noise_dn``), rounding and clipping to 8 bits;
- waves: circular rings about each spinner's centre (wavelength ``wave_length_mm``), ``wave_dn`` high out
  to 0.55 of the body's radius (between its arms), decaying outwards over ``wave_decay_mm``, their phase
  random in every frame; the rings of both spinners add up, on the bath right up to the body's edge;
- body-fixed specular spots: ``body_spots`` Gaussian spots per spinner just inside the rim, at fixed
  body-frame points (they turn with the body, breaking its three-fold symmetry);
- a lamp glint fixed in the lab: a bright band along the part of each body's rim whose outward normal
  faces the lamp (``lamp_azimuth_rad``, lab frame), ``lamp_dn`` at its peak;
- shake: the whole scene shifted by a Gaussian ``shake_px`` per frame and axis; flicker: the whole
  signal scaled by ``1 + flicker * N(0, 1)`` per frame.

Geometry: lab (x, y) mm maps to image (u, v) = (cu + s x, cv - s y), s = ``px_per_mm``, with the image
centre (cu, cv) = ((W - 1) / 2, (H - 1) / 2) on the lab origin; pixel (u, v) is centred on integer
coordinates, as the tracker's calibration assumes. A body's angle theta is counter-clockwise seen from
above (and on screen: no mirror). Truth is exact: theta(t) = theta0 + omega t at t = frame / fps.

Held-out cases. The cases below were fixed before any tuning of the tracker against this renderer. The
tuning (issue 22) tracked only ``TUNING_CASES`` (and variants of them with one effect at a time);
``HELD_OUT_CASES`` were never tracked while the tracker was changed (three frames of the first were
rendered once, to time the renderer, and not looked at). The tests (``test_independent_render.py``)
assert the bounds on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache

import numba
import numpy as np
from scipy.special import erfc
from spinner_sim.outlines import outline_file


@cache
def cad_outline(design: str, chirality: int) -> np.ndarray:
    """The CAD outline (x_mm, y_mm) of ``design`` in the body frame, mirrored (x -> -x) for chirality -1."""
    poly = np.loadtxt(outline_file(design), delimiter=",", skiprows=1, dtype=np.float64)
    if chirality == -1:
        poly = poly[::-1] * np.array([-1.0, 1.0])
    poly.setflags(write=False)
    return poly


@dataclass(frozen=True)
class Body:
    """One spinner: design, chirality, centre (lab mm), angle at t = 0 (rad) and speed (rad/s), CCW."""

    design: str
    chirality: int
    centre_mm: tuple[float, float]
    theta0_rad: float
    omega_rad_s: float


DEFAULT_BODIES = (Body("main", 1, (-14.0, 2.0), 0.4, 0.7), Body("phase_drift", -1, (15.0, -3.0), -1.0, -0.9))


@dataclass(frozen=True)
class Case:
    """One family of frames (see the module docstring for the models)."""

    name: str
    width_px: int = 1280
    height_px: int = 1024
    px_per_mm: float = 11.0
    bodies: tuple[Body, ...] = DEFAULT_BODIES
    fps: float = 3.0
    background_dn: float = 32.0
    body_dn: float = 190.0
    dome: float = 0.06
    blur_px: float = 1.2
    noise_dn: float = 6.0
    shot_dn_per_dn: float = 0.04
    row_noise_dn: float = 0.5
    gradient: float = 0.15
    gradient_azimuth_rad: float = 0.6
    vignette: float = 0.08
    wave_dn: float = 0.0
    wave_length_mm: float = 2.4
    wave_decay_mm: float = 6.0
    body_spots: int = 0
    spot_dn: float = 90.0
    spot_sigma_mm: float = 0.25
    lamp_dn: float = 0.0
    lamp_azimuth_rad: float = 2.4
    lamp_lobe_deg: float = 25.0
    shake_px: float = 0.0
    flicker: float = 0.0
    seed: int = 1

    def theta_rad(self, frame: int) -> np.ndarray:
        """True body angles at ``frame`` (rad, CCW, lab)."""
        t = frame / self.fps
        return np.array([b.theta0_rad + b.omega_rad_s * t for b in self.bodies])


@numba.njit(cache=True)
def _segments_distance(pu: np.ndarray, pv: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                   np.ndarray]:
    """Signed distance (px, > 0 inside) of points to a closed polygon, and the nearest outline points."""
    n, m = pu.size, poly.shape[0]
    sd, qu, qv = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        x, y = pu[i], pv[i]
        best, bu, bv = 1e300, 0.0, 0.0
        crossings = 0
        for j in range(m):
            ax, ay = poly[j, 0], poly[j, 1]
            bx, by = poly[(j + 1) % m, 0], poly[(j + 1) % m, 1]
            ex, ey = bx - ax, by - ay
            t = ((x - ax) * ex + (y - ay) * ey) / max(ex * ex + ey * ey, 1e-12)
            t = min(1.0, max(0.0, t))
            cx, cy = ax + t * ex, ay + t * ey
            d2 = (x - cx) ** 2 + (y - cy) ** 2
            if d2 < best:
                best, bu, bv = d2, cx, cy
            if (ay > y) != (by > y) and ax + (y - ay) * ex / (by - ay) > x:  # crossing number along +u
                crossings += 1
        d = math.sqrt(best)
        sd[i] = d if crossings % 2 == 1 else -d
        qu[i], qv[i] = bu, bv
    return sd, qu, qv


class IndependentRenderer:
    """Frames of one :class:`Case`; ``render(frame)`` -> (mono8 image, true angles rad, true centres px)."""

    def __init__(self, case: Case):
        self.case = case
        w, h = case.width_px, case.height_px
        self.centre_px = ((w - 1) / 2.0, (h - 1) / 2.0)
        u = np.arange(w, dtype=np.float32)[None, :]
        v = np.arange(h, dtype=np.float32)[:, None]
        ca, sa = math.cos(case.gradient_azimuth_rad), math.sin(case.gradient_azimuth_rad)
        # the gradient's coordinate along its azimuth, -0.5 .. 0.5 across the frame
        along = ((u - self.centre_px[0]) * ca - (v - self.centre_px[1]) * sa)
        span = abs(w * ca) + abs(h * sa)
        rr = ((u - self.centre_px[0]) ** 2 + (v - self.centre_px[1]) ** 2) / (0.25 * (w * w + h * h))
        self.illumination = ((1.0 + case.gradient * along / span) * (1.0 - case.vignette * rr)).astype(np.float32)
        self.reach_px = [float(np.max(np.hypot(*cad_outline(b.design, b.chirality).T))) * case.px_per_mm
                         for b in case.bodies]

    def lab_to_px(self, xy_mm: tuple[float, float], shift: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
        s = self.case.px_per_mm
        return (self.centre_px[0] + s * xy_mm[0] + shift[0], self.centre_px[1] - s * xy_mm[1] + shift[1])

    def render(self, frame: int) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float]]]:
        case = self.case
        rng = np.random.default_rng([case.seed, frame])
        shift = tuple(rng.normal(0.0, case.shake_px, 2)) if case.shake_px > 0 else (0.0, 0.0)
        gain = 1.0 + case.flicker * float(rng.standard_normal()) if case.flicker > 0 else 1.0
        thetas = case.theta_rad(frame)
        centres = [self.lab_to_px(b.centre_mm, shift) for b in case.bodies]
        wave_phase = rng.uniform(0.0, 2.0 * math.pi, len(case.bodies))
        signal = self.signal(thetas, centres, wave_phase, gain)
        noisy = signal + np.sqrt(self.variance(signal)) * rng.standard_normal(signal.shape, dtype=np.float32)
        if case.row_noise_dn > 0:
            noisy += rng.normal(0.0, case.row_noise_dn, (case.height_px, 1)).astype(np.float32)
        image = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        return image, thetas, centres

    def variance(self, signal: np.ndarray) -> np.ndarray:
        """The sensor noise's variance per pixel (DN^2) for a noiseless ``signal``; the row offsets left out."""
        return self.case.noise_dn**2 + self.case.shot_dn_per_dn * np.maximum(signal, 0.0)

    def signal(self, thetas: np.ndarray, centres: list[tuple[float, float]], wave_phase: np.ndarray,
               gain: float = 1.0) -> np.ndarray:
        """The noiseless frame (float32 DN) with the bodies at ``thetas`` (rad) and ``centres`` (px)."""
        case = self.case
        s = case.px_per_mm
        signal = np.full((case.height_px, case.width_px), case.background_dn, dtype=np.float32)
        sigma = math.sqrt(case.blur_px**2 + 1.0 / 12.0)
        lamp_u = math.cos(case.lamp_azimuth_rad)
        lamp_v = -math.sin(case.lamp_azimuth_rad)
        for k, (body, theta, (cu, cv)) in enumerate(zip(case.bodies, thetas, centres, strict=True)):
            reach = self.reach_px[k]
            margin = max(reach + 4.0 * sigma, self._wave_reach_px(k)) + 3.0
            u0, u1 = max(0, math.floor(cu - margin)), min(case.width_px, math.ceil(cu + margin) + 1)
            v0, v1 = max(0, math.floor(cv - margin)), min(case.height_px, math.ceil(cv + margin) + 1)
            uu, vv = np.meshgrid(np.arange(u0, u1, dtype=np.float64), np.arange(v0, v1, dtype=np.float64))
            c, sn = math.cos(theta), math.sin(theta)
            outline = cad_outline(body.design, body.chirality)
            x = outline[:, 0] * c - outline[:, 1] * sn
            y = outline[:, 0] * sn + outline[:, 1] * c
            poly = np.stack([cu + s * x, cv - s * y], axis=1)
            near = np.hypot(uu - cu, vv - cv) <= reach + 6.0 * sigma + 2.0
            pu, pv = uu[near], vv[near]
            sd, qu, qv = _segments_distance(pu, pv, poly)
            cover = 0.5 * erfc(-sd / (math.sqrt(2.0) * sigma))
            r_rel = np.hypot(pu - cu, pv - cv) / reach
            body_level = case.body_dn * (1.0 - case.dome * r_rel**2)
            patch = signal[v0:v1, u0:u1]
            bath = patch[near]
            value = bath + (body_level - bath) * cover
            if case.body_spots:
                # fixed body-frame points just inside the rim, on different arms at different radii
                for j in range(case.body_spots):
                    vertex = outline[(17 + 41 * j) % len(outline)] * (0.88 - 0.05 * j)
                    sx = cu + s * (vertex[0] * c - vertex[1] * sn)
                    sy = cv - s * (vertex[0] * sn + vertex[1] * c)
                    spot_sigma = case.spot_sigma_mm * s
                    value += case.spot_dn * np.exp(-0.5 * ((pu - sx) ** 2 + (pv - sy) ** 2) / spot_sigma**2) * cover
            if case.lamp_dn > 0:
                # outward normal at the nearest rim point; the band peaks 0.12 mm inside the rim
                nu, nv = pu - qu, pv - qv
                norm = np.maximum(np.hypot(nu, nv), 1e-9)
                sign = np.where(sd > 0, -1.0, 1.0)
                facing = sign * (nu * lamp_u + nv * lamp_v) / norm
                lobe = np.clip((facing - math.cos(math.radians(case.lamp_lobe_deg)))
                               / (1.0 - math.cos(math.radians(case.lamp_lobe_deg))), 0.0, 1.0)
                band = np.exp(-0.5 * ((sd - 0.12 * s) / max(0.08 * s, sigma)) ** 2)
                value += case.lamp_dn * lobe * band
            patch[near] = value
            if case.wave_dn > 0:
                self._add_waves(signal, (u0, u1, v0, v1), near, cover, centres, wave_phase)
        signal *= self.illumination * np.float32(gain)
        return signal

    def angle_bound_rad(self, body: int, frame: int = 0) -> float:
        """The Cramer-Rao bound (standard deviation, rad) of body ``body``'s angle in one frame of this case
        without its disturbances (waves, spots, glints, shake, flicker): the frame's noise, contrast, blur,
        illumination and outline; the centre estimated jointly (see :func:`rotation_bound_rad`)."""
        thetas = self.case.theta_rad(frame)
        centres = [self.lab_to_px(b.centre_mm) for b in self.case.bodies]
        clean = replace(self.case, wave_dn=0.0, body_spots=0, lamp_dn=0.0)
        quiet = IndependentRenderer(clean) if clean != self.case else self

        def frame_at(d_theta: float, du: float, dv: float) -> np.ndarray:
            t = thetas.copy()
            t[body] += d_theta
            c = list(centres)
            c[body] = (c[body][0] + du, c[body][1] + dv)
            return quiet.signal(t, c, np.zeros(len(c)))

        return rotation_bound_rad(frame_at, quiet.variance(frame_at(0.0, 0.0, 0.0)))

    def _wave_reach_px(self, k: int) -> float:
        """Distance from spinner ``k``'s centre beyond which its rings are tapered to nothing (px)."""
        case = self.case
        return 0.55 * self.reach_px[k] + 2.5 * case.wave_decay_mm * case.px_per_mm if case.wave_dn > 0 else 0.0

    def _add_waves(self, signal: np.ndarray, box: tuple[int, int, int, int], near: np.ndarray, cover: np.ndarray,
                   centres: list[tuple[float, float]], phases: np.ndarray) -> None:
        """Rings of every spinner on the bath of one spinner's box (not on its body: ``1 - cover``)."""
        case = self.case
        u0, u1, v0, v1 = box
        uu, vv = np.meshgrid(np.arange(u0, u1, dtype=np.float32), np.arange(v0, v1, dtype=np.float32))
        k_wave = 2.0 * math.pi / (case.wave_length_mm * case.px_per_mm)
        rings = np.zeros_like(uu)
        for k, ((cu, cv), reach, phase) in enumerate(zip(centres, self.reach_px, phases, strict=True)):
            r = np.hypot(uu - cu, vv - cv)
            beyond = np.maximum(r - 0.55 * reach, 0.0) / (case.wave_decay_mm * case.px_per_mm)
            # tapered smoothly to zero at the wave reach
            taper = np.clip(1.0 - (r / self._wave_reach_px(k)) ** 2, 0.0, 1.0) ** 2
            rings += case.wave_dn * np.cos(k_wave * r - phase) * np.exp(-beyond) * taper
        bath = np.ones_like(uu)
        bath[near] = 1.0 - cover
        patch = signal[v0:v1, u0:u1]
        patch += rings * bath


def rotation_bound_rad(frame_at, variance: np.ndarray, step_rad: float = 1e-3, step_px: float = 0.05) -> float:
    """Cramer-Rao bound (rad, standard deviation) of a body's angle from one frame with independent Gaussian
    pixel noise of ``variance`` (DN^2 per pixel), its centre (u, v) unknown too: sqrt of the angle's entry of the
    inverse Fisher matrix, F_ij = sum (dI/dp_i)(dI/dp_j) / variance. ``frame_at(d_theta, du, dv)``: the noiseless
    frame with the body turned by d_theta (rad) and moved by (du, dv) px; derivatives by central differences.
    The background, contrast and the other bodies are taken as known (a bound no method can beat)."""
    derivs = []
    for k, h in enumerate((step_rad, step_px, step_px)):
        plus = [0.0, 0.0, 0.0]
        minus = [0.0, 0.0, 0.0]
        plus[k], minus[k] = h, -h
        derivs.append(((frame_at(*plus).astype(np.float64) - frame_at(*minus)) / (2.0 * h)).ravel())
    weight = 1.0 / np.asarray(variance, dtype=np.float64).ravel()
    fisher = np.array([[float(np.sum(a * b * weight)) for b in derivs] for a in derivs])
    return math.sqrt(float(np.linalg.inv(fisher)[0, 0]))


def with_changes(case: Case, name: str, **changes) -> Case:
    """``case`` with other settings under a new name."""
    return replace(case, name=name, **changes)


CLEAN = Case("clean")
TUNING_CASES: dict[str, Case] = {c.name: c for c in (
    CLEAN,
    with_changes(CLEAN, "clean 13 px/mm", px_per_mm=13.0, seed=2),
    with_changes(CLEAN, "waves 8 DN", wave_dn=8.0, noise_dn=5.0, seed=3),
    with_changes(CLEAN, "waves 25 DN, shake 0.3 px, flicker 3 %", wave_dn=25.0, shake_px=0.3, flicker=0.03,
                 seed=4),
    with_changes(CLEAN, "waves 25 DN, shake, flicker, body spots", wave_dn=25.0, shake_px=0.3, flicker=0.03,
                 body_spots=2, seed=5),
    with_changes(CLEAN, "lamp glint, waves 15 DN, shake 0.5 px, flicker 5 %", lamp_dn=60.0, wave_dn=15.0,
                 shake_px=0.5, flicker=0.05, seed=6),
)}
"""The cases the tracker's tuning looked at."""

HELD_OUT_CASES: dict[str, Case] = {c.name: c for c in (
    with_changes(CLEAN, "held-out clean 640 x 480 at 12.5 px/mm", width_px=640, height_px=480, px_per_mm=12.5,
                 bodies=(Body("main", 1, (-11.0, 1.0), 2.0, 0.5), Body("phase_lock", 1, (11.5, -1.5), -0.3, 0.8)),
                 blur_px=1.0, noise_dn=5.0, gradient=0.2, gradient_azimuth_rad=-1.0, seed=11),
    with_changes(CLEAN, "held-out lamp glint 80 DN, waves 12 DN, 13 px/mm", px_per_mm=13.0, lamp_dn=80.0,
                 lamp_azimuth_rad=-0.7, wave_dn=12.0, seed=12),
    with_changes(CLEAN, "held-out waves 20 DN, spots, shake 0.4 px, flicker 4 %, 10 px/mm", px_per_mm=10.0,
                 width_px=1024, height_px=768, wave_dn=20.0, wave_length_mm=3.1, body_spots=2, spot_dn=70.0,
                 shake_px=0.4, flicker=0.04, blur_px=1.4, noise_dn=7.0,
                 bodies=(Body("phase_lock", 1, (-13.0, -2.0), 1.1, -0.6), Body("main", -1, (14.0, 2.5), 0.2, 1.1)),
                 seed=13),
)}
"""Kept out of the tuning (decided before it): other frame sizes, scales, designs and strengths."""


@dataclass(frozen=True)
class Tracked:
    """A case tracked: errors (frames, spinners) in degrees, each spinner's constant offset (modulo 120
    degrees, over its OK frames) removed; the OK mask; the phase difference's error (degrees, no offset
    removed: the tracker starts from the true angles); and the statuses."""

    error_deg: np.ndarray
    ok: np.ndarray
    phase_error_deg: np.ndarray
    statuses: list[list[str]]

    def rms_max_deg(self) -> tuple[float, float]:
        """RMS and largest |error| over the OK frames, the worse of the spinners (degrees)."""
        rms = [math.sqrt(float(np.mean(e[m] ** 2))) if m.any() else math.inf
               for e, m in zip(self.error_deg.T, self.ok.T, strict=True)]
        worst = [float(np.max(np.abs(e[m]))) if m.any() else math.inf
                 for e, m in zip(self.error_deg.T, self.ok.T, strict=True)]
        return max(rms), max(worst)

    @property
    def not_ok_share(self) -> float:
        return 1.0 - float(self.ok.mean())


def track_case(case: Case, frames: int, **config) -> Tracked:
    """Track ``frames`` frames of ``case`` with the tracker's defaults (``config``: TrackerConfig overrides)."""
    from spinner_tracker.calibration import Calibration
    from spinner_tracker.config import TrackerConfig
    from spinner_tracker.tracker import Tracker

    renderer = IndependentRenderer(case)
    cal = Calibration(px_per_mm=case.px_per_mm, centre_px=renderer.centre_px)
    tracker = Tracker(TrackerConfig(calibration=cal, initial_theta_rad=tuple(case.theta_rad(0)), **config))
    theta, truth, ok, statuses = [], [], [], []
    for k in range(frames):
        image, true, _ = renderer.render(k)
        ms = tracker.process(image, k / case.fps, k)
        theta.append([m.theta_rad for m in ms])
        truth.append(true)
        ok.append([str(m.status) in ("OK", "REACQUIRED") for m in ms])
        statuses.append([str(m.status) for m in ms])
    period = 2.0 * math.pi / 3.0
    d = np.asarray(theta) - np.asarray(truth)
    mask = np.asarray(ok)
    wrapped = (d + 0.5 * period) % period - 0.5 * period
    offset = np.array([np.angle(np.mean(np.exp(3j * wrapped[mask[:, i], i]))) / 3.0 if mask[:, i].any() else 0.0
                       for i in range(d.shape[1])])
    err = (d - offset + 0.5 * period) % period - 0.5 * period
    phase = d[:, 1] - d[:, 0]
    phase = (phase + 0.5 * period) % period - 0.5 * period
    return Tracked(np.degrees(err), mask, np.degrees(phase), statuses)
