"""Validated parameters of the spinner wave-interaction model (units: mm, g, s, rad).

One frozen structure, :class:`SimParams`, holds everything a run needs. The defaults
are the reference run of MODEL_NOTES.md (paper Fig. 2 / 5a): two co-chiral "main"
spinners 28 mm apart, 90 Hz, 1.6 g, started at theta = (0, 0.8) rad with their free
speed 0.19 rad/s, six revolutions, RK45 at rtol 1e-3 / atol 1e-6.

Build it in code, from a nested dict (:func:`from_dict`), from YAML
(:func:`load_yaml`), and change single values with dotted ``key=value`` overrides
(:func:`apply_overrides`), e.g. ``drive.frequency_hz=70`` or ``spinners.1.theta0_rad=0.9``.
Every invalid value raises ``ValueError`` naming the field. Keys follow the lab's one
vocabulary (``frequency_hz``, ``gamma_g``, ``d_mm``); the earlier ``drive.f_hz`` and
``spacing_mm`` are still read as aliases (:data:`KEY_ALIASES`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from spinner_common.validate import finite, positive

from .constants import ALPHA, G_MM_S2, MU_G_MM_S, RHO_G_MM3, SIGMA_G_S2
from .outlines import DESIGNS, outline_radius_mm

__all__ = ["DESIGNS"]  # the designs are the shipped outlines' (spinner_sim.outlines); re-exported here

METHODS = ("RK45", "DOP853")
"""Dormand-Prince integrators of scipy.integrate.solve_ivp offered here."""

TORQUE_METHODS = ("direct", "map")
"""How the wave torques are evaluated: point-pair sums, or periodic maps of fixed pairs (dynamics.SpinnerModel)."""

DEFAULT_MAP_REL_TOL = 1e-9
"""Error target of a torque map, measured against its samples, relative to max|tau| (pair_map)."""

# Reference values (paper Appendix A/B and MODEL_NOTES.md "Units and parameters"); the fluid's
# and alpha live with the wave force (wave_force.RHO_G_MM3, SIGMA_G_S2, MU_G_MM_S, G_MM_S2, ALPHA).
REF_F_HZ = 90.0
REF_GAMMA_G = 1.6  # peak bath acceleration in units of g
REF_TAU_NU_S = 0.53  # viscous time scale (Appendix B)
REF_INERTIA_G_MM2 = 0.64  # moment of inertia (CAD)
REF_MASS_G = 0.078  # spinner mass (not used by the wave force)
REF_FREE_SPEED_RAD_S = 0.19  # isolated spinner at 90 Hz, 1.6 g
REF_SPACING_MM = 28.0
REF_THETA0_RAD = (0.0, 0.8)
REF_REVOLUTIONS = 6


@dataclass(frozen=True)
class Fluid:
    """Bath liquid: density g/mm^3, surface tension g/s^2 (= mN/m), dynamic viscosity g/(mm s)."""

    rho_g_mm3: float = RHO_G_MM3
    sigma_g_s2: float = SIGMA_G_S2
    mu_g_mm_s: float = MU_G_MM_S
    g_mm_s2: float = G_MM_S2

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, positive(f"fluid.{f.name}", getattr(self, f.name)))


@dataclass(frozen=True)
class Drive:
    """Shaker drive: frequency in Hz, peak acceleration in units of g (gamma/g)."""

    frequency_hz: float = REF_F_HZ
    gamma_g: float = REF_GAMMA_G

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency_hz", positive("drive.frequency_hz", self.frequency_hz))
        gamma = finite("drive.gamma_g", self.gamma_g)
        if gamma < 0.0:
            raise ValueError(f"drive.gamma_g must be >= 0, got {self.gamma_g!r}")
        object.__setattr__(self, "gamma_g", gamma)


@dataclass(frozen=True)
class Spinner:
    """One spinner on a fixed centre.

    ``chirality`` s = +1 or -1 mirrors the skeleton (x -> -s x, MODEL_NOTES.md);
    ``free_speed_rad_s`` is Omega_n, the speed in isolation (CCW seen from above > 0);
    ``theta0_rad`` and ``omega0_rad_s`` are the initial angle and speed (``None``:
    start at the free speed).
    """

    position_mm: tuple[float, float] = (0.0, 0.0)
    design: str = "main"
    chirality: int = 1
    free_speed_rad_s: float = REF_FREE_SPEED_RAD_S
    theta0_rad: float = 0.0
    omega0_rad_s: float | None = None

    def validate(self, name: str) -> Spinner:
        """Return a normalised copy; ``name`` (e.g. ``spinners.0``) prefixes error messages."""
        pos = self.position_mm
        if isinstance(pos, str) or not isinstance(pos, Sequence) or len(pos) != 2:
            raise ValueError(f"{name}.position_mm must be a pair (x, y) in mm, got {pos!r}")
        pos_t = (finite(f"{name}.position_mm[0]", pos[0]), finite(f"{name}.position_mm[1]", pos[1]))
        if self.design not in DESIGNS:
            raise ValueError(f"{name}.design must be one of {DESIGNS}, got {self.design!r}")
        if isinstance(self.chirality, bool) or self.chirality not in (1, -1):
            raise ValueError(f"{name}.chirality must be +1 or -1, got {self.chirality!r}")
        omega0 = self.omega0_rad_s
        return Spinner(
            position_mm=pos_t,
            design=self.design,
            chirality=int(self.chirality),
            free_speed_rad_s=finite(f"{name}.free_speed_rad_s", self.free_speed_rad_s),
            theta0_rad=finite(f"{name}.theta0_rad", self.theta0_rad),
            omega0_rad_s=None if omega0 is None else finite(f"{name}.omega0_rad_s", omega0),
        )

    @property
    def initial_speed_rad_s(self) -> float:
        """omega(0): ``omega0_rad_s`` if set, else the free speed."""
        return self.free_speed_rad_s if self.omega0_rad_s is None else self.omega0_rad_s


@dataclass(frozen=True)
class Integrator:
    """solve_ivp options and the simulated span.

    ``t_end_s`` defaults to six revolutions at the reference free speed;
    ``sample_hz`` > 0 samples the dense solution at that rate (3 fps like the
    experiment), ``None`` returns the solver's own steps.
    """

    method: str = "RK45"
    rtol: float = 1e-3
    atol: float = 1e-6
    t_end_s: float = REF_REVOLUTIONS * 2.0 * math.pi / REF_FREE_SPEED_RAD_S
    sample_hz: float | None = None
    max_step_s: float | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"integrator.method must be one of {METHODS}, got {self.method!r}")
        for name in ("rtol", "atol", "t_end_s"):
            object.__setattr__(self, name, positive(f"integrator.{name}", getattr(self, name)))
        for name in ("sample_hz", "max_step_s"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, positive(f"integrator.{name}", getattr(self, name)))


def reference_spinners(spacing_mm: float = REF_SPACING_MM) -> tuple[Spinner, Spinner]:
    """The reference pair: co-chiral main spinners on the x axis, ``spacing_mm`` apart."""
    return (
        Spinner(position_mm=(-spacing_mm / 2.0, 0.0), theta0_rad=REF_THETA0_RAD[0]),
        Spinner(position_mm=(spacing_mm / 2.0, 0.0), theta0_rad=REF_THETA0_RAD[1]),
    )


@dataclass(frozen=True)
class SimParams:
    """Everything one simulation needs; validated on construction.

    ``inertia_g_mm2`` is I (it fixes the point mass m = I / sum r^2 and the inertia
    of the equation of motion); ``mass_g`` is M, kept for reference only (not used by
    the wave force). ``cutoff_mm``: spinner pairs whose centres are farther apart are
    skipped (``None``: all pairs interact); see ``dynamics.cutoff_error_bound``.
    ``min_gap_mm``: required clearance between two spinners' bodies: centres must be more than
    the two outline radii (the real bodies, :func:`spinner_sim.outlines.outline_radius_mm`) plus
    ``min_gap_mm`` apart, else their arms would touch.
    """

    fluid: Fluid = field(default_factory=Fluid)
    drive: Drive = field(default_factory=Drive)
    spinners: tuple[Spinner, ...] = field(default_factory=reference_spinners)
    tau_nu_s: float = REF_TAU_NU_S
    alpha: float = ALPHA
    inertia_g_mm2: float = REF_INERTIA_G_MM2
    mass_g: float = REF_MASS_G
    integrator: Integrator = field(default_factory=Integrator)
    cutoff_mm: float | None = None
    min_gap_mm: float = 0.0

    def __post_init__(self) -> None:
        spinners = tuple(self.spinners)
        if len(spinners) < 1:
            raise ValueError("spinners must hold at least one spinner")
        for i, s in enumerate(spinners):
            if not isinstance(s, Spinner):
                raise ValueError(f"spinners.{i} must be a Spinner, got {s!r}")
        checked = tuple(s.validate(f"spinners.{i}") for i, s in enumerate(spinners))
        object.__setattr__(self, "spinners", checked)
        for name in ("tau_nu_s", "alpha", "inertia_g_mm2", "mass_g"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        gap = finite("min_gap_mm", self.min_gap_mm)
        if gap < 0.0:
            raise ValueError(f"min_gap_mm must be >= 0, got {self.min_gap_mm!r}")
        object.__setattr__(self, "min_gap_mm", gap)
        if self.cutoff_mm is not None:
            object.__setattr__(self, "cutoff_mm", positive("cutoff_mm", self.cutoff_mm))
        check_spacing(checked, gap)

    @property
    def n(self) -> int:
        """Number of spinners."""
        return len(self.spinners)

    def replace(self, **changes: Any) -> SimParams:
        """A validated copy with top-level fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (YAML-ready); ``from_dict(p.to_dict()) == p``."""
        d = dataclasses.asdict(self)
        d["spinners"] = [dict(s, position_mm=list(s["position_mm"])) for s in d["spinners"]]
        return d


def check_spacing(spinners: Sequence[Spinner], min_gap_mm: float = 0.0) -> None:
    """Refuse coincident spinners or spinners whose arms would touch (ValueError naming both).

    The limit is twice the largest outline radius of the designs present plus ``min_gap_mm``
    (checked once, here: the model, the simulator node and the run use it).
    """
    import numpy as np

    if len(spinners) < 2:
        return
    min_distance_mm = 2.0 * max(outline_radius_mm(s.design) for s in spinners) + min_gap_mm
    c = np.array([s.position_mm for s in spinners], dtype=float)
    # Sort by x so that only neighbours within min_distance in x need checking (O(N log N)).
    order = np.argsort(c[:, 0], kind="stable")
    cs = c[order]
    for k in range(len(cs) - 1):
        j_end = np.searchsorted(cs[:, 0], cs[k, 0] + min_distance_mm, side="right")
        if j_end <= k + 1:
            continue
        dist = np.hypot(*(cs[k + 1 : j_end] - cs[k]).T)
        bad = np.nonzero(dist <= min_distance_mm)[0]
        if bad.size:
            a, b = sorted((int(order[k]), int(order[k + 1 + bad[0]])))
            what = "coincide" if dist[bad[0]] == 0.0 else "overlap: their arms would touch"
            raise ValueError(
                f"spinners.{a}.position_mm and spinners.{b}.position_mm {what}: centre distance "
                f"{dist[bad[0]]:.6g} mm <= {min_distance_mm:.6g} mm (2 x outline radius + min_gap_mm)"
            )


_SECTIONS: dict[str, type] = {"fluid": Fluid, "drive": Drive, "integrator": Integrator}

KEY_ALIASES: dict[str, str] = {"drive.f_hz": "drive.frequency_hz", "spacing_mm": "d_mm"}
"""Earlier config keys, still read: alias -> key."""


def _unalias(data: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``data`` with the aliased keys of :data:`KEY_ALIASES` renamed (ValueError if both given)."""
    out = dict(data)
    for alias, key in KEY_ALIASES.items():
        *parent, leaf = alias.split(".")
        _, _, new_leaf = key.rpartition(".")
        holder = out
        if parent:
            if not isinstance(out.get(parent[0]), Mapping) or leaf not in out[parent[0]]:
                continue
            holder = out[parent[0]] = dict(out[parent[0]])
        if leaf in holder:
            if new_leaf in holder:
                raise ValueError(f"give either {key} or its alias {alias}, not both")
            holder[new_leaf] = holder.pop(leaf)
    return out


def _build(cls: type, data: Any, name: str) -> Any:
    if isinstance(data, cls):
        return data
    if not isinstance(data, Mapping):
        raise ValueError(f"{name} must be a mapping, got {data!r}")
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"unknown field {name}.{unknown[0]} (known: {', '.join(sorted(known))})")
    kwargs = dict(data)
    if cls is Spinner and "position_mm" in kwargs and isinstance(kwargs["position_mm"], list):
        kwargs["position_mm"] = tuple(kwargs["position_mm"])
    try:
        return cls(**kwargs)
    except TypeError as exc:  # e.g. a nested value of the wrong shape
        raise ValueError(f"{name}: {exc}") from None


def from_dict(data: Mapping[str, Any] | None) -> SimParams:
    """Build validated :class:`SimParams` from a nested mapping; missing keys keep defaults.

    ``spinners`` is a list of mappings (fields of :class:`Spinner`); instead of it,
    ``d_mm`` places the reference pair at that centre spacing.
    """
    data = _unalias(data or {})
    kwargs: dict[str, Any] = {}
    spacing = data.pop("d_mm", None)
    if "spinners" in data:
        if spacing is not None:
            raise ValueError("give either spinners or d_mm, not both")
        raw = data.pop("spinners")
        if not isinstance(raw, Sequence) or isinstance(raw, str | bytes):
            raise ValueError(f"spinners must be a list of spinner mappings, got {raw!r}")
        kwargs["spinners"] = tuple(_build(Spinner, s, f"spinners.{i}") for i, s in enumerate(raw))
    elif spacing is not None:
        kwargs["spinners"] = reference_spinners(positive("d_mm", spacing))
    for key, cls in _SECTIONS.items():
        if key in data:
            kwargs[key] = _build(cls, data.pop(key), key)
    known = {f.name for f in dataclasses.fields(SimParams)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"unknown field {unknown[0]} (known: {', '.join(sorted(known | {'d_mm'}))})")
    kwargs.update(data)
    return SimParams(**kwargs)


def read_yaml_dict(path: str | Path) -> dict[str, Any]:
    """The raw mapping of a run YAML (not yet validated)."""
    text = Path(path).read_text()
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return dict(data)


def load_yaml(path: str | Path, overrides: Sequence[str] = ()) -> SimParams:
    """Read a run YAML (the :func:`from_dict` layout) and apply ``key=value`` overrides."""
    return from_dict(apply_overrides(read_yaml_dict(path), overrides))


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply dotted ``key=value`` overrides (values parsed as YAML) to a nested dict copy.

    Keys may index lists (``spinners.1.theta0_rad=0.9``); an index one past the end
    appends a new spinner (``spinners.2.position_mm=[0, 30]``).
    """
    import copy

    out: dict[str, Any] = _unalias(copy.deepcopy(dict(data)))
    if "spinners" not in out and any(o.split("=", 1)[0].startswith("spinners.") for o in overrides):
        spacing = out.pop("d_mm", REF_SPACING_MM)
        out["spinners"] = [dataclasses.asdict(s) for s in reference_spinners(spacing)]
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"override {item!r} must look like key=value")
        key, text = item.split("=", 1)
        key = KEY_ALIASES.get(key.strip(), key.strip())
        parts = key.split(".")
        if not all(parts):
            raise ValueError(f"override key {key!r} is empty or malformed")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        node: Any = out
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            where = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) > len(node):
                    raise ValueError(f"override {key!r}: {where} is not an index 0..{len(node)}")
                idx = int(part)
                if idx == len(node):
                    node.append({})
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, [] if part == "spinners" else {})
            else:
                raise ValueError(f"override {key!r}: {where} is inside a non-container value")
    return out
