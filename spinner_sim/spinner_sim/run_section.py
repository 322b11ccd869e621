"""The simulator's part of a run description -> the simulator node's parameters (ROS-free).

Sections owned here: ``spinners`` (a list; each ``design``, ``chirality``, ``position_mm``,
``free_speed_rad_s``, ``theta0_rad``) or, instead, ``lattice`` (:mod:`spinner_sim.lattice`; the
rendered frame is then sized to hold it unless ``camera`` gives ``width_px``/``height_px``),
``sim`` (``output``, ``follow_shaker``, ``seed`` and the
model and rendering assumptions ``gamma_ref_g``, ``free_speed_exponent``, ``tau_nu_s``,
``illumination_gradient``, ``jitter_mm``, and ``method_torques``: ``direct`` or ``map``), ``camera``
(the rendered camera: ``width_px``, ``height_px``, ``px_per_mm``, ``frame_rate_hz``, ``noise_dn``, ``blur_px``,
``compressed``; the realism preset ``realism``, clean or lab, and any of its effect parameters,
:data:`spinner_sim.realism.EFFECT_PARAMS`) and the top-level ``real_time_factor``. Read from the
shaker's section: ``drive.frequency_hz`` and ``drive.gamma_g`` (the simulator's own drive until a
shaker/state arrives). Every value is checked against the ParamSpecs the node declares
(:mod:`spinner_sim.node_params`), the spacing of the spinners by the model's own check
(:func:`spinner_sim.params.check_spacing`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from spinner_common.params import ConfigError, checked_value, section_values

from .lattice import frame_size_px, lattice_spinners
from .node_params import PARAMS
from .params import Spinner, check_spacing
from .realism import EFFECT_PARAMS

SECTIONS = ("spinners", "lattice", "sim", "camera", "real_time_factor")
"""Top-level keys of a run description this package owns."""

SPINNER_KEYS = {"design": "designs", "chirality": "chiralities", "free_speed_rad_s": "free_speeds_rad_s",
                "theta0_rad": "theta0_rad"}
"""Keys of one spinner (besides ``position_mm``) -> the node's per-spinner list parameter."""

SIM_KEYS = {"output": "output_mode", "follow_shaker": "follow_shaker", "seed": "seed", "gamma_ref_g": "gamma_ref_g",
            "free_speed_exponent": "free_speed_exponent", "tau_nu_s": "tau_nu_s",
            "illumination_gradient": "illumination_gradient", "jitter_mm": "jitter_mm",
            "method_torques": "method_torques"}
CAMERA_KEYS = {k: k for k in ("width_px", "height_px", "px_per_mm", "frame_rate_hz", "noise_dn", "blur_px",
                               "realism", *(s.name for s in EFFECT_PARAMS))}
COMPRESSED = ("png", "")
"""``camera.compressed``: also publish a lossless PNG copy of each frame, or not."""

RUN_DEFAULTS = {"real_time_factor": 8.0, "publish_compressed": True}
"""Where a run's default differs from the bare node's: faster than real time, PNG copies recorded."""

_SPECS = {s.name: s for s in PARAMS}
_DEFAULT_SPINNER = Spinner()


def _spinner(i: int, raw: Any, problems: list[str]) -> dict[str, Any]:
    """One spinner with every key (defaults filled), its problems appended to ``problems``."""
    where = f"spinners[{i}]"
    if not isinstance(raw, Mapping):
        problems.append(f"{where} must be a mapping, got {raw!r}")
        return {}
    d = _DEFAULT_SPINNER
    out: dict[str, Any] = {"design": d.design, "chirality": d.chirality, "position_mm": list(d.position_mm),
                           "free_speed_rad_s": d.free_speed_rad_s, "theta0_rad": d.theta0_rad}
    for key, value in raw.items():
        if key == "position_mm":
            if not isinstance(value, (list, tuple)) or len(value) != 2:
                problems.append(f"{where}.position_mm must be [x, y] in mm, got {value!r}")
                continue
            spec = _SPECS["positions_x_mm"]
            typed, problem = checked_value(spec, list(value), f"{where}.position_mm")
        elif key in SPINNER_KEYS:
            typed, problem = checked_value(_SPECS[SPINNER_KEYS[key]].item_spec(), value, f"{where}.{key}")
        else:
            known = ", ".join(sorted([*SPINNER_KEYS, "position_mm"]))
            typed, problem = None, f"{where}.{key}: unknown key (known: {known})"
        if problem:
            problems.append(problem)
        else:
            out[key] = typed
    return out


def spinners_of(run: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The spinners of run description ``run``, each with every key (defaults filled in).

    No ``spinners`` key: one default spinner; a ``lattice`` gives its spinners (a ``spinners``
    list beside it must be its expansion, as a session's run.yaml holds both). Raises ConfigError
    with every problem found (keys, types, ranges, designs, chiralities; then spinners whose arms
    would touch).
    """
    raw = run.get("spinners")
    if "lattice" in run:
        expanded, problems = lattice_spinners(run["lattice"])
        if raw is not None and not problems and raw != expanded:
            problems.append("give either spinners or lattice, not both")
        if problems:
            raise ConfigError(problems)
        raw = expanded
    raw = [{}] if raw is None else raw
    if not isinstance(raw, list) or not raw:
        raise ConfigError([f"spinners must be a non-empty list of spinner mappings, got {raw!r}"])
    problems: list[str] = []
    spinners = [_spinner(i, s, problems) for i, s in enumerate(raw)]
    if not problems:
        try:
            check_spacing([Spinner(position_mm=tuple(s["position_mm"]), design=s["design"]) for s in spinners])
        except ValueError as exc:
            problems.append(str(exc))
    if problems:
        raise ConfigError(problems)
    return spinners


def sim_parameters(run: Mapping[str, Any]) -> dict[str, Any]:
    """The simulator node's parameters for run description ``run`` (without the run's start-up
    orchestration: clock publishing, start delay, awaited subscribers), whose spinners are
    normalised by :func:`spinners_of` (as ``spinner_lab.run_config`` passes them).

    ``output_mode`` is always among them (which nodes a run starts depends on it). Raises
    ConfigError with every problem found, one line each.
    """
    problems: list[str] = []
    params: dict[str, Any] = {**RUN_DEFAULTS, "output_mode": _SPECS["output_mode"].default}
    spinners = run.get("spinners") or []
    if spinners:
        params.update(designs=[s["design"] for s in spinners], chiralities=[s["chirality"] for s in spinners],
                      positions_x_mm=[s["position_mm"][0] for s in spinners],
                      positions_y_mm=[s["position_mm"][1] for s in spinners],
                      free_speeds_rad_s=[s["free_speed_rad_s"] for s in spinners],
                      theta0_rad=[s["theta0_rad"] for s in spinners])
    drive = run.get("drive") if isinstance(run.get("drive"), Mapping) else {}
    shared = {k: drive[k] for k in ("frequency_hz", "gamma_g") if k in drive}
    for section, raw, keys in (("drive", shared, None), ("sim", run.get("sim"), SIM_KEYS)):
        values, found = section_values(section, raw, PARAMS, keys)
        params.update(values)
        problems += found
    camera = run.get("camera")
    if isinstance(camera, Mapping) and "compressed" in camera:
        compressed = camera["compressed"] or ""
        if compressed not in COMPRESSED:
            problems.append(f"camera.compressed = {compressed!r} is not one of {', '.join(map(repr, COMPRESSED))}")
        params["publish_compressed"] = compressed == "png"
        camera = {k: v for k, v in camera.items() if k != "compressed"}
    values, found = section_values("camera", camera, PARAMS, CAMERA_KEYS)
    params.update(values)
    problems += found
    if "lattice" in run and spinners and not found:
        size = frame_size_px(spinners, params.get("px_per_mm", _SPECS["px_per_mm"].default))
        params.setdefault("width_px", size[0])
        params.setdefault("height_px", size[1])
    if "real_time_factor" in run:
        typed, problem = checked_value(_SPECS["real_time_factor"], run["real_time_factor"], "real_time_factor")
        problems += [problem] if problem else []
        params["real_time_factor"] = typed
    if problems:
        raise ConfigError(problems)
    return params


def is_run_description(data: Mapping[str, Any]) -> bool:
    """Whether a parsed YAML is a run description rather than the model's own layout
    (:func:`spinner_sim.params.from_dict`): it holds a key that layout does not have."""
    from .params import KEY_ALIASES, SimParams

    model_keys = {f.name for f in dataclasses.fields(SimParams)} | {"d_mm", *KEY_ALIASES}
    return bool(set(data) - model_keys)


def model_config(run: Mapping[str, Any]) -> dict[str, Any]:
    """The model's configuration (the :func:`spinner_sim.params.from_dict` layout) of a run description:
    its spinners, its drive (``frequency_hz``, ``gamma_g``), ``sim.tau_nu_s`` and ``duration_s`` as the simulated span.

    Raises ConfigError with every problem of the spinners and the drive.
    """
    problems: list[str] = []
    try:
        spinners = spinners_of(run)
    except ConfigError as exc:
        problems += exc.problems
        spinners = []
    drive = run.get("drive") if isinstance(run.get("drive"), Mapping) else {}
    values, found = section_values("drive", {k: drive[k] for k in ("frequency_hz", "gamma_g") if k in drive}, PARAMS)
    problems += found
    sim = run.get("sim") if isinstance(run.get("sim"), Mapping) else {}
    tau, found = section_values("sim", {k: sim[k] for k in ("tau_nu_s",) if k in sim}, PARAMS)
    problems += found
    if problems:
        raise ConfigError(problems)
    out: dict[str, Any] = {"spinners": spinners, "drive": values, **tau}
    if "duration_s" in run:
        out["integrator"] = {"t_end_s": run["duration_s"]}
    return out
