"""What the rig's overhead camera adds to a drawing of spinners: waves, strobe, shake, flicker, glints.

:class:`CameraRealism` holds one parameter per effect (0 turns it off); the
presets ``clean`` (all off: the flat, uniformly lit bath of earlier versions) and
``lab`` (the rig as we estimate it) choose them. The renderer
(:mod:`spinner_sim.render`) applies them; this module holds the physics.

Optics (the documented choice): the intensity caustics of a plain light. An
overhead lamp lights the bath's plain, matt bottom through the wavy surface. A
surface tilted by grad h refracts a vertical ray by (1 - 1/n) grad h, so at the
bottom (depth D) the ray lands displaced by (1 - 1/n) D grad h, and the bottom's
irradiance is the inverse Jacobian of that map, to first order

    I / I_0 = 1 - kappa nabla^2 h,    kappa = (1 - 1/n) D

(crests, nabla^2 h < 0, focus the light: bright rings). The camera sees that
irradiance times the bottom's reflectance (``SceneStyle.background_dn`` times the
illumination field). The way back up displaces the image of the bottom by
(1 - 1/n) D |grad h| < 0.05 mm, under a pixel: neglected. The factor is
clipped at 0 where the linear model would fold (caustic cusps, far beyond the
model's amplitudes). h is the model's own wavefield (:mod:`spinner_sim.wavefield`),
scaled by ``wave_gain``; n = 1.41 (water-glycerol of the bath's density,
1149.5 kg/m^3, about 60 wt % glycerol), D = 5.7 mm (the bath's depth, RIG_NOTES).
The spinners' bodies are opaque and dry on top: no caustics on them.

Strobe: the exposure of frame k starts at its nominal time plus a Gaussian
trigger jitter (the camera's clock is not the shaker's) and lasts
``exposure_s``. The bath phase at the start is phi = 2 pi f t; with an integer
f / fps (90 Hz at 3 fps) the pattern is frozen but for the jitter, otherwise it
advances by 2 pi f / fps per frame. Everything the waves do is linear in h, so
the exposure's average is Re[H e^{i phi} e^{i omega tau/2} sinc(omega tau / 2)].

Camera shake: the shaker's vibration reaches the camera mount; the image moves by
``shake_px_per_g`` px per g of bath acceleration, along an ellipse at the drive
frequency (u: A cos phi, v: 0.6 A sin phi; an assumption), sampled at each
exposure's phase; the picture moves as a whole (bath, spinners, waves).

Flicker: the lamp's brightness ripples at ``flicker_hz`` (twice the mains) by
+-``flicker`` (fraction), averaged over the exposure.

Specular glints: the lamp, ``lamp_azimuth_deg`` from the image's +x axis seen from
the bath and a few degrees off the camera's axis, is reflected (a) by the
spinners' rounded top rim where its outward normal points at the lamp (within
``glint_lobe_deg``; peak ``glint_dn``, on the rim, brightness following the body's
heave 0.6 + 0.4 cos phi) and (b) by the meniscus around each body, which slopes
down towards it: a thin highlight ``meniscus_offset_mm`` outside the rim on the
side facing away from the lamp (peak ``meniscus_dn``; its distance breathes by
+-30 % with the bath phase). Both move over the body as it turns, since the lamp
stays put.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import lru_cache

import numpy as np
from spinner_common.params import ParamSpec, checked_value

from .outlines import load_outline

RIM_SPACING_MM = 0.04
"""Arc-length spacing of the rim samples that carry glints and highlights, mm."""


EFFECT_PARAMS = [
    ParamSpec("wave_gain", 0.0, "the model's wave height times this (0: flat bath; 1: the model)", 0.0, 20.0),
    ParamSpec("refractive_index", 1.41, "the bath liquid's refractive index (caustic strength)", 1.0, 3.0),
    ParamSpec("bath_depth_mm", 5.7, "depth of the bath over its lit bottom, mm (caustic strength)", 0.0, 100.0),
    ParamSpec("exposure_s", 0.0, "camera exposure time, s (averages the strobed waves and the flicker)", 0.0, 1.0),
    ParamSpec("trigger_jitter_s", 0.0, "sigma of each exposure's start against the drive, s", 0.0, 1.0),
    ParamSpec("shake_px_per_g", 0.0, "image shake amplitude, px per g of bath acceleration", 0.0, 50.0),
    ParamSpec("flicker", 0.0, "lamp brightness ripple amplitude, fraction", 0.0, 0.99),
    ParamSpec("flicker_hz", 100.0, "lamp ripple frequency, Hz", 0.1, 1e4),
    ParamSpec("glint_dn", 0.0, "peak of the rim glints, DN", 0.0, 255.0),
    ParamSpec("glint_lobe_deg", 6.0, "angular half-width of the rim glints, degrees", 0.1, 90.0),
    ParamSpec("meniscus_dn", 0.0, "peak of the meniscus highlight, DN", 0.0, 255.0),
    ParamSpec("meniscus_offset_mm", 0.6, "distance of the meniscus highlight outside the rim, mm", 0.0, 10.0),
    ParamSpec("lamp_azimuth_deg", 35.0, "the lamp's direction seen from the bath, degrees CCW from image +x",
              -360.0, 360.0),
]
"""One parameter per field of :class:`CameraRealism` (same name; default: the ``clean`` preset's), each with its
range: the node declares these, a run description's ``camera`` section sets them."""
_DEFAULT = {spec.name: spec.default for spec in EFFECT_PARAMS}


@dataclass(frozen=True)
class CameraRealism:
    """Effects of a real camera over a real bath: one field per parameter of ``EFFECT_PARAMS`` (meaning, unit,
    range, default); every effect is off at its zero value."""

    wave_gain: float = _DEFAULT["wave_gain"]
    refractive_index: float = _DEFAULT["refractive_index"]
    bath_depth_mm: float = _DEFAULT["bath_depth_mm"]
    exposure_s: float = _DEFAULT["exposure_s"]
    trigger_jitter_s: float = _DEFAULT["trigger_jitter_s"]
    shake_px_per_g: float = _DEFAULT["shake_px_per_g"]
    flicker: float = _DEFAULT["flicker"]
    flicker_hz: float = _DEFAULT["flicker_hz"]
    glint_dn: float = _DEFAULT["glint_dn"]
    glint_lobe_deg: float = _DEFAULT["glint_lobe_deg"]
    meniscus_dn: float = _DEFAULT["meniscus_dn"]
    meniscus_offset_mm: float = _DEFAULT["meniscus_offset_mm"]
    lamp_azimuth_deg: float = _DEFAULT["lamp_azimuth_deg"]

    def __post_init__(self) -> None:
        problems = [p for spec in EFFECT_PARAMS if (p := checked_value(spec, getattr(self, spec.name), spec.name)[1])]
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def caustic_mm(self) -> float:
        """kappa = (1 - 1/n) D, mm: the bottom's irradiance is 1 - kappa nabla^2 h."""
        return (1.0 - 1.0 / self.refractive_index) * self.bath_depth_mm

    @property
    def has_glints(self) -> bool:
        return self.glint_dn > 0 or self.meniscus_dn > 0


PRESETS: dict[str, CameraRealism] = {
    "clean": CameraRealism(),
    "lab": CameraRealism(wave_gain=1.0, exposure_s=0.002, trigger_jitter_s=0.001, shake_px_per_g=0.25,
                         flicker=0.03, glint_dn=60.0, glint_lobe_deg=3.0, meniscus_dn=60.0),
}
"""``clean``: no effect. ``lab``: the model's waves, 2 ms exposures with 1 ms trigger jitter,
0.4 px shake at 1.6 g, 3 % lamp flicker, rim glints (60 DN, 3 degree lobe) and a meniscus
highlight 0.6 mm off the rim (60 DN). The hard scenes of :mod:`spinner_sim.hard_frames`
go further."""


def realism_preset(name: str, **overrides: float) -> CameraRealism:
    """The preset ``name`` ("clean" or "lab") with single parameters replaced (ValueError naming a bad one)."""
    if name not in PRESETS:
        raise ValueError(f"realism: unknown preset {name!r}; expected one of {tuple(PRESETS)}")
    known = {f.name for f in fields(CameraRealism)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"realism: unknown parameter {unknown[0]!r}; known: {', '.join(sorted(known))}")
    return replace(PRESETS[name], **overrides)


@dataclass(frozen=True)
class BathState:
    """The drive at a frame: frequency (Hz), peak acceleration (g) and the frame's nominal time (s)."""

    frequency_hz: float
    gamma_g: float
    t_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.frequency_hz) and self.frequency_hz > 0):
            raise ValueError(f"frequency_hz: must be finite and > 0, got {self.frequency_hz!r}")
        if not (math.isfinite(self.gamma_g) and self.gamma_g >= 0):
            raise ValueError(f"gamma_g: must be finite and >= 0, got {self.gamma_g!r}")
        if not math.isfinite(self.t_s):
            raise ValueError(f"t_s: must be finite, got {self.t_s!r}")


@dataclass(frozen=True)
class Exposure:
    """One frame's exposure: bath phase at its start (rad), the exposure-averaged wave factor
    (multiplies H e^{i phase}), the lamp's relative brightness and the image shift (px)."""

    phase_rad: float
    wave_factor: complex
    brightness: float
    shift_px: tuple[float, float]


def _sinc_average(omega_rad_s: float, tau_s: float) -> complex:
    """Mean of e^{i omega t} over t in [0, tau]: e^{i omega tau / 2} sinc(omega tau / 2)."""
    half = 0.5 * omega_rad_s * tau_s
    return complex(math.cos(half), math.sin(half)) * (math.sin(half) / half if half > 1e-12 else 1.0)


def exposure(realism: CameraRealism, bath: BathState | None, rng: np.random.Generator) -> Exposure:
    """The exposure of a frame (``rng``: the frame's own seeded generator, for the trigger jitter)."""
    if bath is None:
        return Exposure(0.0, 0j, 1.0, (0.0, 0.0))
    jitter = rng.normal(0.0, realism.trigger_jitter_s) if realism.trigger_jitter_s > 0 else 0.0
    t = bath.t_s + jitter
    omega = 2.0 * math.pi * bath.frequency_hz
    phase = math.fmod(omega * t, 2.0 * math.pi)
    wave = realism.wave_gain * bath.gamma_g * _sinc_average(omega, realism.exposure_s)
    brightness = 1.0
    if realism.flicker > 0:
        w_f = 2.0 * math.pi * realism.flicker_hz
        ripple = complex(math.cos(w_f * t), math.sin(w_f * t)) * _sinc_average(w_f, realism.exposure_s)
        brightness = 1.0 + realism.flicker * ripple.real
    amp = realism.shake_px_per_g * bath.gamma_g
    shift = (amp * math.cos(phase), 0.6 * amp * math.sin(phase))
    return Exposure(phase, wave, brightness, shift)


@lru_cache(maxsize=8)
def rim_samples(design: str, chirality: int, spacing_mm: float = RIM_SPACING_MM) -> tuple[np.ndarray, np.ndarray]:
    """Points evenly spaced along the outline (body frame, mm) and their outward unit normals, (K, 2) each."""
    poly = load_outline(design, chirality)
    x, y = poly[:, 0], poly[:, 1]
    ccw = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) > 0
    closed = np.vstack([poly, poly[:1]])
    seg = np.diff(closed, axis=0)
    length = np.hypot(*seg.T)
    s_vertex = np.concatenate([[0.0], np.cumsum(length)])
    s = np.arange(0.0, s_vertex[-1], spacing_mm)
    points = np.column_stack([np.interp(s, s_vertex, closed[:, 0]), np.interp(s, s_vertex, closed[:, 1])])
    edge = np.minimum(np.searchsorted(s_vertex, s, side="right") - 1, len(seg) - 1)
    tangent = seg[edge] / length[edge, None]
    normal = np.column_stack([tangent[:, 1], -tangent[:, 0]]) * (1.0 if ccw else -1.0)
    # smooth the polygon's piecewise-constant normals over ~0.2 mm (the CAD section's facets)
    k = max(1, round(0.1 / spacing_mm))
    kernel = np.ones(2 * k + 1)
    padded = np.vstack([normal[-k:], normal, normal[:k]])
    smooth = np.column_stack([np.convolve(padded[:, i], kernel, "valid") for i in (0, 1)])
    smooth /= np.hypot(*smooth.T)[:, None]
    points.setflags(write=False)
    smooth.setflags(write=False)
    return points, smooth


def specular_spots(realism: CameraRealism, design: str, chirality: int, centre_mm: np.ndarray, theta_rad: float,
                   phase_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Lab positions (M, 2) mm and peak values (M,) DN of one spinner's glint and highlight samples.

    Each sample is a point of a line highlight; the renderer splats them and blurs
    with its spot width. Lab angles: the lamp's azimuth is taken in the lab frame.
    """
    points, normals = rim_samples(design, chirality)
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    rot = np.array([[c, -s], [s, c]])
    p = points @ rot.T + centre_mm
    n = normals @ rot.T
    lamp = math.radians(realism.lamp_azimuth_deg)
    cos_to_lamp = n[:, 0] * math.cos(lamp) + n[:, 1] * math.sin(lamp)
    lobe = math.radians(realism.glint_lobe_deg)
    out_p, out_v = [], []
    if realism.glint_dn > 0:
        w = np.exp(-(np.arccos(np.clip(cos_to_lamp, -1, 1)) / lobe) ** 2)
        keep = w > 0.02
        out_p.append(p[keep] - 0.05 * n[keep])  # on the rounded rim, just inside the outline
        out_v.append(realism.glint_dn * (0.6 + 0.4 * math.cos(phase_rad)) * w[keep])
    if realism.meniscus_dn > 0:
        w = np.exp(-(np.arccos(np.clip(-cos_to_lamp, -1, 1)) / (4.0 * lobe)) ** 2)
        keep = w > 0.02
        offset = realism.meniscus_offset_mm * (1.0 + 0.3 * math.cos(phase_rad))
        out_p.append(p[keep] + offset * n[keep])
        out_v.append(realism.meniscus_dn * w[keep])
    if not out_p:
        return np.empty((0, 2)), np.empty(0)
    return np.vstack(out_p), np.concatenate(out_v)
