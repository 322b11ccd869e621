"""The shaker's part of a run description -> the shaker node's parameters (ROS-free).

Sections owned here: ``drive`` (``frequency_hz``, ``gamma_g``, ``ramp_g_s``: the set point
the shaker ramps to at start-up) and ``shaker`` (optional: ``backend`` and the node's other
settings, plus the chosen backend's own parameters). Every value is checked against the
ParamSpecs the node declares (:mod:`shaker_bridge.node_params`), and the start-up set point
against the safety ceiling and the drive map, so that the run refuses what the node would.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from spinner_common.params import ConfigError, section_values

from shaker_bridge.backends import backend_class
from shaker_bridge.commissioning_file import commissioning_problems, load_commissioning
from shaker_bridge.drive_map import DriveMap
from shaker_bridge.injection import parse_injection
from shaker_bridge.node_params import PARAMS, node_param_specs
from shaker_bridge.safety import DEFAULT_TABLE, FaradayTable, SafetyCeiling

SECTIONS = ("drive", "shaker")
"""Top-level keys of a run description this package owns."""

DRIVE_KEYS = ("frequency_hz", "gamma_g", "ramp_g_s")
RUN_SET = ("autostart", "frame_id", *DRIVE_KEYS)
"""Node parameters a run sets itself (the drive section) or never changes."""

DEFAULT_BACKEND = {"sim": "sim", "hardware": "nidaqmx"}
"""The backend of a run by its mode, unless ``shaker.backend`` names another."""


def shaker_parameters(run: Mapping[str, Any]) -> dict[str, Any]:
    """The shaker node's parameters for run description ``run`` (a parsed mapping).

    The node ramps to the drive set point at start-up (``autostart``). A backend with a
    ``seed`` parameter (the simulated plant) gets the run's ``sim.seed`` unless
    ``shaker.seed`` is given. Raises ConfigError with every problem found, one line each.
    """
    problems: list[str] = []
    shaker = run.get("shaker")
    raw_backend = shaker.get("backend") if isinstance(shaker, Mapping) else None
    backend = raw_backend if raw_backend is not None else DEFAULT_BACKEND.get(run.get("mode"), "sim")
    specs = PARAMS
    if not isinstance(backend, str):
        problems.append(f"shaker.backend must be a string, got {backend!r}")
    else:
        try:
            specs = node_param_specs(backend)
        except ValueError as exc:
            problems.append(f"shaker.backend: {exc}")
    params: dict[str, Any] = {"backend": backend, "autostart": True}
    drive, found = section_values("drive", run.get("drive"), specs, {k: k for k in DRIVE_KEYS})
    params.update(drive)
    problems += found
    keys = {s.name: s.name for s in specs if s.name not in RUN_SET}
    own, found = section_values("shaker", shaker, specs, keys)
    params.update(own)
    problems += found
    for text in filter(None, params.get("inject", [])):
        try:
            parse_injection(text)
        except ValueError as exc:
            problems.append(f"shaker.inject: {exc}")
    seed_spec = next((s for s in specs if s.name == "seed"), None)
    sim = run.get("sim")
    seed = sim.get("seed") if isinstance(sim, Mapping) else None
    if seed_spec is not None and "seed" not in params and isinstance(seed, int) and not seed_spec.check(seed):
        params["seed"] = seed
    if params.get("commissioning_file") and not problems:
        problems += _apply_commissioning(params)
    if not problems:
        problems += _setpoint_problems(params, {s.name: s.default for s in specs})
    if problems:
        raise ConfigError(problems)
    return params


def _apply_commissioning(params: dict[str, Any]) -> list[str]:
    """The commissioning file gives the drive map (unless one is named); its sensitivities must be the rig's."""
    try:
        c = load_commissioning(params["commissioning_file"])
    except ValueError as exc:
        return [f"shaker.commissioning_file: {exc}"]
    if not params.get("drive_map_file"):
        params["drive_map_file"] = str(c.drive_map_path)
    signed = params.get("calibration_v_per_g")
    return [f"shaker.commissioning_file: {p}" for p in commissioning_problems(
        c, sensitivity_v_per_g=tuple(signed) if signed and any(signed) else None)]


def _setpoint_problems(params: dict[str, Any], defaults: dict[str, Any]) -> list[str]:
    """Why the node would refuse its start-up set point: the safety ceiling or the drive map."""
    value = {**defaults, **params}
    f_hz, gamma_g = value["frequency_hz"], value["gamma_g"]
    try:
        table = FaradayTable.load(value["faraday_table_file"] or DEFAULT_TABLE)
        ceiling = SafetyCeiling(table, value["ceiling_g"], value["margin"])
    except (OSError, ValueError) as exc:
        return [f"shaker.faraday_table_file: {exc}"]
    problems = []
    if gamma_g > 0:
        ok, reason = ceiling.check_setpoint(f_hz, gamma_g)
        if not ok:
            problems.append(f"drive.gamma_g = {gamma_g} at drive.frequency_hz = {f_hz}: {reason}")
    backend = backend_class(value["backend"])
    if not backend.knows_its_calibration and not any(value["calibration_v_per_g"]):
        problems.append(f"shaker.calibration_v_per_g is required with the {value['backend']} backend "
                        "(the two accelerometers' commissioned sensitivities, V/g)")
    map_path = value["drive_map_file"] or backend.default_drive_map
    if map_path is None:
        problems.append(f"shaker.drive_map_file is required with the {value['backend']} backend "
                        "(the map of a commissioning sweep)")
    else:
        try:
            drive_map = DriveMap.load(map_path)
        except (OSError, ValueError) as exc:
            return [*problems, f"shaker.drive_map_file: {exc}"]
        if not drive_map.covers(f_hz):
            problems.append(f"drive.frequency_hz = {f_hz} is outside the drive map "
                            f"{drive_map.f_hz[0]:.4g}..{drive_map.f_hz[-1]:.4g} Hz")
    return problems
