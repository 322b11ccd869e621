"""Lattices of spinners in a run description: ``lattice: {kind, n, spacing_mm, ...}`` -> the spinner list (mm, rad).

Keys: ``kind`` (line | ring | square | hexagonal), ``n`` (spinners, 2..100; a ring needs 3),
``spacing_mm`` (nearest-neighbour centre distance), ``chirality`` (+1 / -1, default 1),
``design`` (default main), ``free_speed_rad_s`` (default the model's 0.19), ``spread_rad_s``
(optional, >= 0: each free speed is drawn from a normal distribution of this standard
deviation about ``free_speed_rad_s``, as the paper's individuals differ by +-0.03 rad/s) and
``seed`` (default 0) for that draw and for the initial angles, drawn uniformly over one period
2 pi/3 (a lattice started all at theta = 0 would sit on an exactly symmetric state).

Sites, centred on the origin: ``line`` along x; ``ring`` on a circle whose chord between
neighbours is the spacing; ``square`` and ``hexagonal`` the n sites of the square / triangular
lattice nearest the origin (ties by angle), so that 7 hexagonal sites are a centre and its
six neighbours and 9 square ones a 3 x 3 block. Ids follow that order (1 = the first site).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .outlines import DESIGNS
from .params import REF_FREE_SPEED_RAD_S

KINDS = ("line", "ring", "square", "hexagonal")
MAX_SPINNERS = 100
KEYS = ("kind", "n", "spacing_mm", "chirality", "design", "free_speed_rad_s", "spread_rad_s", "seed")
FRAME_MARGIN_MM = 12.0
"""Clearance between the outermost spinner centres and the rendered frame's edge (a spinner's reach is ~6 mm)."""


def _nearest_sites(n: int, basis: np.ndarray) -> np.ndarray:
    """The n sites of the lattice spanned by ``basis`` (2, 2) nearest the origin, ties broken by angle."""
    r = math.ceil(math.sqrt(n)) + 2
    i, j = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    xy = i.reshape(-1, 1) * basis[0] + j.reshape(-1, 1) * basis[1]
    dist = np.round(np.hypot(xy[:, 0], xy[:, 1]), 9)
    angle = np.round(np.mod(np.arctan2(xy[:, 1], xy[:, 0]), 2.0 * math.pi), 9)
    return xy[np.lexsort((angle, dist))[:n]]


def sites_mm(kind: str, n: int, spacing_mm: float) -> np.ndarray:
    """(n, 2) centres of lattice ``kind`` with nearest neighbours ``spacing_mm`` apart, centred on the origin."""
    if kind == "line":
        xy = np.column_stack([np.arange(n) * spacing_mm, np.zeros(n)])
    elif kind == "ring":
        radius = spacing_mm / (2.0 * math.sin(math.pi / n))
        a = 2.0 * math.pi * np.arange(n) / n
        xy = radius * np.column_stack([np.cos(a), np.sin(a)])
    elif kind == "square":
        xy = _nearest_sites(n, np.array([[1.0, 0.0], [0.0, 1.0]])) * spacing_mm
    elif kind == "hexagonal":
        xy = _nearest_sites(n, np.array([[1.0, 0.0], [0.5, math.sqrt(3.0) / 2.0]])) * spacing_mm
    else:
        raise ValueError(f"lattice.kind must be one of {', '.join(KINDS)}, got {kind!r}")
    return xy - xy.mean(axis=0)


def _number(raw: Mapping[str, Any], key: str, default: Any, problems: list[str], lo: float | None = None,
            strict: bool = False) -> float:
    value = raw.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        problems.append(f"lattice.{key} = {value!r} must be a finite number")
        return float(default) if default is not None else math.nan
    if lo is not None and (value <= lo if strict else value < lo):
        problems.append(f"lattice.{key} = {value!r} must be {'>' if strict else '>='} {lo:g}")
    return float(value)


def lattice_spinners(raw: Any) -> tuple[list[dict[str, Any]], list[str]]:
    """The spinners (each ``design``, ``chirality``, ``position_mm``, ``free_speed_rad_s``, ``theta0_rad``)
    of a ``lattice`` section, and every problem found in it (the spinners are [] if there is one)."""
    if not isinstance(raw, Mapping):
        return [], [f"lattice must be a mapping ({', '.join(KEYS)}), got {raw!r}"]
    problems = [f"lattice.{k}: unknown key (known: {', '.join(KEYS)})" for k in raw if k not in KEYS]
    for key in ("kind", "n", "spacing_mm"):
        if key not in raw:
            problems.append(f"lattice.{key} is required")
    kind = raw.get("kind")
    if "kind" in raw and kind not in KINDS:
        problems.append(f"lattice.kind = {kind!r} is not one of {', '.join(KINDS)}")
    n = raw.get("n", 2)
    least = 3 if kind == "ring" else 2
    if isinstance(n, bool) or not isinstance(n, int) or not least <= n <= MAX_SPINNERS:
        problems.append(f"lattice.n = {n!r} must be an integer in [{least}, {MAX_SPINNERS}]")
    spacing = _number(raw, "spacing_mm", 28.0, problems, 0.0, strict=True)
    free = _number(raw, "free_speed_rad_s", REF_FREE_SPEED_RAD_S, problems)
    spread = _number(raw, "spread_rad_s", 0.0, problems, 0.0)
    chirality = raw.get("chirality", 1)
    if chirality not in (1, -1) or isinstance(chirality, bool):
        problems.append(f"lattice.chirality = {chirality!r} must be 1 or -1")
    design = raw.get("design", "main")
    if design not in DESIGNS:
        problems.append(f"lattice.design = {design!r} is not one of {', '.join(DESIGNS)}")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        problems.append(f"lattice.seed = {seed!r} must be an integer >= 0")
    if problems:
        return [], problems
    rng = np.random.default_rng(seed)
    theta0 = rng.uniform(0.0, 2.0 * math.pi / 3.0, n)
    speeds = free + spread * rng.standard_normal(n) if spread > 0.0 else np.full(n, free)
    return [{"design": design, "chirality": int(chirality), "position_mm": [float(x), float(y)],
             "free_speed_rad_s": float(w), "theta0_rad": float(t)}
            for (x, y), w, t in zip(sites_mm(kind, n, spacing), speeds, theta0, strict=True)], []


def frame_size_px(spinners: list[dict[str, Any]], px_per_mm: float) -> tuple[int, int]:
    """(width, height) of a camera frame that holds every spinner with FRAME_MARGIN_MM all round (even sizes)."""
    xy = np.array([s["position_mm"] for s in spinners], dtype=float)
    half = np.max(np.abs(xy), axis=0) + FRAME_MARGIN_MM  # the frame is centred on the origin
    w, h = (2 * math.ceil(v * px_per_mm) for v in half)
    return int(w), int(h)
