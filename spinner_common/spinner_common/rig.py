"""The rig description file, ROS-free: what belongs to the rig rather than to one run.

A run description names it (``rig: rig.yaml``, relative to the run description); every
command that needs the rig (``commission``, ``check``, ``run``) reads it here::

    name: rig-A                        # recorded with every session
    fluid: {name: water-glycerol, rho_kg_m3: 1149.5, sigma_n_m: 0.067, mu_pa_s: 0.01, depth_mm: 5.7}
    shaker:                            # the shaker node's parameters (shaker_bridge/node_params.py)
      backend: nidaqmx
      device: Dev1                     # ... and the backend's own (NidaqmxBackend.PARAMS)
      calibration_v_per_g: [0.1021, -0.0987]
      commissioning_file: commissioning/commissioning.yaml
    camera: {px_per_mm: 12.0, frame_rate_hz: 30.0}
    tracker: {source: "aravis:..."}

Besides ``name`` and ``fluid``, each top-level key is a section of a run description,
checked later by the package that owns it; here only the file's shape is checked. Values
of keys ending in ``_file`` are paths relative to the rig file (made absolute on reading).
In a run, the run's own keys override the rig's key by key (:func:`apply_rig`).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import yaml

FLUID_NUMBERS = ("rho_kg_m3", "sigma_n_m", "mu_pa_s", "depth_mm", "temperature_c")
"""Numeric keys a ``fluid`` mapping may hold (besides ``name``)."""


def fluid_problems(fluid: Any, where: str = "fluid") -> list[str]:
    """Why a ``fluid`` mapping is malformed ([] if fine): a name and positive finite properties."""
    if fluid is None:
        return []
    if not isinstance(fluid, Mapping):
        return [f"{where} must be a mapping (name, {', '.join(FLUID_NUMBERS)}), got {fluid!r}"]
    problems = []
    for key, value in fluid.items():
        if key == "name":
            if not isinstance(value, str):
                problems.append(f"{where}.name must be a string, got {value!r}")
        elif key not in FLUID_NUMBERS:
            problems.append(f"{where}.{key}: unknown key (known: name, {', '.join(FLUID_NUMBERS)})")
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or (value <= 0 and key != "temperature_c"):
            problems.append(f"{where}.{key} must be a positive number, got {value!r}")
    return problems


def load_rig(path: str | Path, sections: Collection[str] | None = None) -> dict[str, Any]:
    """Read a rig file: ``name``, ``fluid`` and the given ``sections`` (None: any mapping); ``*_file`` paths
    made absolute.

    ValueError naming every problem (unreadable file, unknown or malformed keys).
    """
    p = Path(path)
    try:
        raw = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ValueError(f"cannot read the rig description {p}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"the rig description {p} is not valid YAML: {exc}") from None
    if not isinstance(raw, Mapping):
        raise ValueError(f"the rig description {p} must be a mapping, got {type(raw).__name__}")
    problems = []
    rig: dict[str, Any] = {}
    for key, value in raw.items():
        if key == "name":
            if not isinstance(value, str):
                problems.append(f"{p}: name must be a string, got {value!r}")
            rig[key] = value
        elif key == "fluid":
            problems += [f"{p}: {x}" for x in fluid_problems(value)]
            rig[key] = dict(value) if isinstance(value, Mapping) else value
        elif sections is not None and key not in sections:
            problems.append(f"{p}: {key}: unknown key (known: name, fluid, {', '.join(sections)})")
        elif not isinstance(value, Mapping):
            problems.append(f"{p}: {key} must be a mapping, got {value!r}")
        else:
            rig[key] = {k: str((p.parent / v).resolve()) if k.endswith("_file") and isinstance(v, str) and v else v
                        for k, v in value.items()}
    if problems:
        raise ValueError("; ".join(problems))
    return rig


def apply_rig(run: Mapping[str, Any], base_dir: Path, sections: Collection[str]) -> dict[str, Any]:
    """The run description ``run`` with the rig it names merged in (unchanged if it names none).

    Each of the rig's sections is the base of the run's section of the same name; the run's
    ``fluid`` (if any) wins over the rig's. ``rig`` becomes ``{file, name}`` (for the session).
    """
    ref = run.get("rig")
    if ref is None or isinstance(ref, Mapping):
        return dict(run)
    if not isinstance(ref, str) or not ref:
        raise ValueError(f"rig must be the path of a rig description, got {ref!r}")
    path = (base_dir / ref).resolve()
    rig = load_rig(path, sections)
    merged = dict(run)
    for key, section in rig.items():
        if key in ("name", "fluid"):
            continue
        own = run.get(key)
        merged[key] = {**section, **own} if isinstance(own, Mapping) else (section if own is None else own)
    if "fluid" in rig and run.get("fluid") is None:
        merged["fluid"] = rig["fluid"]
    merged["rig"] = {"file": str(path), "name": rig.get("name", path.stem)}
    return merged
