"""The shadow node's parameters and the run's ``shadow`` section, ROS-free.

The shadow believes what the simulated rig is built from: the spinners, the drive law and tau_nu are the
simulator node's own ParamSpecs (:data:`spinner_sim.node_params.PARAMS`, the rig's calibrated values in a run),
read the way the simulator reads them (:func:`spinner_sim.node_params.rig_params`). Its own parameters say how
it predicts and judges (:class:`spinner_sim.shadow.ShadowSettings`).

Run section (owned here): ``shadow: {enabled: false, horizon_s: 60, period_s: 0, fit: true, fit_min_s: 10,
fit_window_s: 20, tolerance_rad: 0.1, divergence_s: 30}``; off unless ``enabled`` (hardware and emulated runs
included: not on by default yet). Its belief comes from the simulator's reading of the same run description
(``spinners``, ``sim``, ``drive``, ``camera.frame_rate_hz``): in a simulated run the plant's own parameters
(matched), on the rig its calibrated ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from spinner_common.params import ConfigError, ParamSpec, section_values

from .node_params import PARAMS as SIM_PARAMS
from .node_params import rig_params
from .rig import DriveAssumption
from .shadow import Shadow, ShadowSettings

BELIEF_NAMES = ("designs", "chiralities", "positions_x_mm", "positions_y_mm", "free_speeds_rad_s", "theta0_rad",
                "frequency_hz", "gamma_g", "gamma_ref_g", "free_speed_exponent", "tau_nu_s", "method_torques",
                "frame_rate_hz")
"""The simulator's parameters the shadow shares (its belief; ``frame_rate_hz``: the tracker's rate)."""

OWN_PARAMS = [
    ParamSpec("horizon_s", 60.0, "how far ahead each prediction reaches, s", 1.0, 3600.0),
    ParamSpec("period_s", 0.0, "time between predictions, s (0: once per revolution at the fitted free speed)",
              0.0, 3600.0),
    ParamSpec("fit", True, "fit the free speeds from the run so far (false: the calibrated ones)"),
    ParamSpec("fit_min_s", 10.0, "shortest stretch under one drive the free speeds are fitted from, s", 0.1, 3600.0),
    ParamSpec("fit_window_s", 20.0, "the free speeds are fitted from the last this many seconds under a steady drive",
              1.0, 36000.0),
    ParamSpec("tolerance_rad", 0.1, "prediction error RMS above which a sustained error is a divergence, rad",
              1e-4, 1.0472),
    ParamSpec("divergence_s", 30.0, "measured time the divergence RMS is taken over, s", 1.0, 3600.0),
]
PARAMS = [*(s for s in SIM_PARAMS if s.name in BELIEF_NAMES), *OWN_PARAMS]
"""Every parameter of the shadow node."""

SECTIONS = ("shadow",)
"""Top-level keys of a run description this module owns."""
SECTION_PARAMS = [ParamSpec("enabled", False, "start the shadow node with the run"), *OWN_PARAMS]


def defaults() -> dict[str, Any]:
    """Every parameter's default."""
    return {s.name: s.default for s in PARAMS}


def settings_of(v: Mapping[str, Any]) -> ShadowSettings:
    """The shadow's settings from parameter values."""
    return ShadowSettings(horizon_s=v["horizon_s"], frame_rate_hz=v["frame_rate_hz"],
                          period_s=v["period_s"] or None, fit=v["fit"], fit_min_s=v["fit_min_s"],
                          fit_window_s=v["fit_window_s"],
                          tolerance_rad=v["tolerance_rad"], divergence_s=v["divergence_s"])


def shadow_of(v: Mapping[str, Any]) -> Shadow:
    """A :class:`Shadow` from parameter values (ValueError naming a bad one)."""
    v = {**defaults(), **v}
    return Shadow(rig_params(v), DriveAssumption(v["gamma_ref_g"], v["free_speed_exponent"]), settings_of(v),
                  v["method_torques"])


def shadow_parameters(run: Mapping[str, Any], sim_params: Mapping[str, Any]) -> dict[str, Any]:
    """The shadow node's parameters for run description ``run`` ({} when the section does not enable it), its
    belief from ``sim_params`` (the simulator's reading of the same description). ConfigError with every problem
    of the section, one line each."""
    values, problems = section_values("shadow", run.get("shadow"), SECTION_PARAMS)
    if problems:
        raise ConfigError(problems)
    if not values.pop("enabled", False):
        return {}
    return {**{k: sim_params[k] for k in BELIEF_NAMES if k in sim_params}, **values}
