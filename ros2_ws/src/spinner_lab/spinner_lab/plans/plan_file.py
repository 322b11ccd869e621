"""The plan file: a run description (the graph a plan starts once) plus the steps to drive it through.

Layout (see ``data/plans/fig3b.yaml``)::

    name: fig3b
    run: {...}          # a run description (spinner-lab run's layout); its duration_s is unused; without a
                        # mode, a rig (run.rig) with a real shaker backend makes it a hardware plan (mode_of)
    defaults: {...}     # step keys every step takes unless it gives its own
    steps: [{...}, ...] # one mapping of step keys per step

Step keys are :data:`STEP_PARAMS`; a step's peak acceleration is ``gamma_g`` or, from the peak
displacement ``displacement_mm`` = a, gamma = a (2 pi f)^2 / g. Times are run time: simulated
seconds in sim mode, wall seconds on hardware. Every problem is reported at once
(:class:`~spinner_common.params.ConfigError`), before anything starts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml
from spinner_common.params import ConfigError, ParamSpec, section_values
from spinner_common.rig import load_rig

from spinner_lab import run_config
from spinner_lab.run_config import RunConfig

G_MM_S2 = 9806.65
"""Standard gravity, mm/s^2 (gamma_g is in units of g)."""

MEASURES = ("phase", "free_speed", "spin_down")
"""What a step measures (``measure``)."""

MIN_SPIN_DOWN_FRAME_RATE_HZ = 30.0
"""A spin-down (tau_nu ~ 0.5 s) needs frames this often (3 fps sees one frame of it)."""

STEP_PARAMS = (
    ParamSpec("label", "", "a name for the step (in the results table)"),
    ParamSpec("measure", "phase", "phase: settle the phase, hold, the pair's phase and mode; free_speed: settle "
              "the speeds, hold, each spinner's mean speed; spin_down: settle the speeds, cut the drive, fit each "
              "spinner's decay Omega0 exp(-t/tau_nu)", choices=MEASURES),
    ParamSpec("frequency_hz", 90.0, "drive frequency, Hz", 1.0, 1000.0),
    ParamSpec("gamma_g", 1.6, "peak bath acceleration, g (or give displacement_mm)", 0.0, 10.0),
    ParamSpec("displacement_mm", 0.049, "peak bath displacement a = gamma / omega^2, mm (gamma follows f^2)",
              1e-6, 10.0),
    ParamSpec("ramp_time_s", 0.0, "ramp time to the step's drive, s (0: the shaker's configured rate)", 0.0, 3600.0),
    ParamSpec("initial_phase_rad", 0.0, "simulation: start the step from theta = (0, this) via sim/reset",
              -100.0, 100.0),
    ParamSpec("settle_tolerance_rad", 0.02, "settled when the one-revolution mean phase varies less than this "
              "over a revolution, rad", 1e-6, 3.2),
    ParamSpec("settle_timeout_s", 3600.0, "give up settling after this long (run time), s; the step goes on", 1.0,
              1e6),
    ParamSpec("hold_revolutions", 6.0, "revolutions held (and analysed) once settled", 0.1, 1e4),
    ParamSpec("hold_timeout_s", 7200.0, "longest hold (run time), s (a stopped pair never completes its revolutions)",
              1.0, 1e6),
    ParamSpec("from_rest", False, "rig: stop the drive and wait until the pair has stopped before the step (a "
              "new initial phase from the bath); simulation: the reset to initial_phase_rad does that"),
    ParamSpec("rest_timeout_s", 120.0, "longest wait for the pair to stop (run time), s", 1.0, 1e5),
    ParamSpec("operator_prompt", "", "ask the operator this before the step and wait for the answer"),
    ParamSpec("d_mm", 0.0, "centre spacing of the pair, mm (0: the run's); simulation: the spinners are moved along "
              "their axis about their midpoint; rig: the plan asks the operator to move the magnets, then continues",
              0.0, 1000.0),
    ParamSpec("delta_omega_rad_s", 0.0, "free speed of spinner 2 minus spinner 1's, rad/s at the sim's gamma_ref_g "
              "(Fig. 6g; spinner 1 keeps the run's; absent: the run's pair); simulation: set on the simulated rig; "
              "rig: the plan asks the operator to put in such a pair", -10.0, 10.0),
    ParamSpec("speed_window_s", 1.0, "free_speed, spin_down: the speeds have settled when their means over this "
              "window differ from the window before's by less than speed_tolerance, s (run time)", 0.01, 1e4),
    ParamSpec("speed_tolerance", 0.005, "free_speed, spin_down: relative change of the windowed mean speeds "
              "taken as settled", 1e-6, 1.0),
    ParamSpec("decay_s", 3.0, "spin_down: run time the decay is tracked after the cut, s (several tau_nu)", 0.1,
              1e4),
)
"""Every key a step (or ``defaults``) may hold."""

TOP_LEVEL_KEYS = ("name", "run", "defaults", "steps", "suspenders", "pictures")

PICTURE_PARAMS = (
    ParamSpec("model_curve", False, "overlay the model's mean phase (spinner-lab sweep, from 3 initial phases) on "
              "phase_vs_d.png"),
    ParamSpec("model_points", 15, "values of d / lambda of the model's curve", 2, 500),
)
"""The ``pictures`` section: what the summary pictures show."""

SUSPENDER_PARAMS = (
    ParamSpec("shaker_fault", True, "suspend while the shaker is in FAULT (resume when cleared)"),
    ParamSpec("spinner_lost", True, "suspend while a spinner is LOST"),
    ParamSpec("resume_after_s", 2.0, "wall seconds a cleared condition must stay clear before resuming", 0.0, 600.0),
    ParamSpec("abort_after_s", 300.0, "abort the plan when suspended for longer than this, wall s", 1.0, 1e6),
)
"""The ``suspenders`` section: when the plan waits instead of measuring."""


def plans_dir() -> Path:
    """The shipped plans (``spinner_lab/data/plans``)."""
    return Path(str(files("spinner_lab") / "data" / "plans"))


@dataclass(frozen=True)
class PlanConfig:
    """A validated plan: its name, the run it starts, its steps (every key filled in), its suspenders."""

    name: str
    run: RunConfig
    steps: tuple[dict[str, Any], ...]
    suspenders: dict[str, Any]
    raw: dict[str, Any]
    pictures: dict[str, Any] = field(default_factory=dict)

    @property
    def sim(self) -> bool:
        """Whether the plan drives the simulated rig."""
        return self.run.mode == "sim"

    def sim_value(self, name: str) -> Any:
        """The simulated rig's parameter ``name`` (the run's, else the node's default)."""
        from spinner_sim.node_params import PARAMS

        return self.run.sim_params.get(name, next(p.default for p in PARAMS if p.name == name))


def mode_of(run: Mapping[str, Any]) -> str:
    """The plan's mode: the run's ``mode`` when it gives one; else ``hardware`` when the rig it names drives a real
    shaker (its ``shaker.backend`` is not the simulated plant), else ``sim``. So one plan file runs on the
    simulated rig or on the rig with nothing changed but the rig's name."""
    if "mode" in run:
        return run["mode"]
    rig = run.get("rig")
    if not isinstance(rig, str) or not rig:
        return "sim"
    try:
        shaker = load_rig(rig).get("shaker") or {}
    except ValueError:
        return "sim"  # the run's own check names the rig's problem
    return "hardware" if shaker.get("backend", "sim") != "sim" else "sim"


def gamma_from_displacement_g(displacement_mm: float, frequency_hz: float) -> float:
    """Peak acceleration (g) of a sinusoidal displacement of amplitude ``displacement_mm`` at ``frequency_hz``."""
    return displacement_mm * (2.0 * math.pi * frequency_hz) ** 2 / G_MM_S2


def _step(index: int, defaults: dict[str, Any], raw: Any, problems: list[str]) -> dict[str, Any]:
    where = f"steps[{index}]"
    given, found = section_values(where, raw, STEP_PARAMS)
    problems += found
    merged = {**defaults, **given}
    if "gamma_g" in given and "displacement_mm" in given:
        problems.append(f"{where}: give gamma_g or displacement_mm, not both")
    if "gamma_g" in given:
        merged.pop("displacement_mm", None)
    elif "displacement_mm" in given:
        merged.pop("gamma_g", None)
    step = {s.name: merged.get(s.name, s.default) for s in STEP_PARAMS}
    if "gamma_g" not in merged and "displacement_mm" in merged:
        step["gamma_g"] = gamma_from_displacement_g(merged["displacement_mm"], step["frequency_hz"])
    elif "gamma_g" not in merged:
        problems.append(f"{where}: no drive amplitude (give gamma_g or displacement_mm here or in defaults)")
    if "displacement_mm" not in merged:
        step["displacement_mm"] = step["gamma_g"] * G_MM_S2 / (2.0 * math.pi * step["frequency_hz"]) ** 2
    step["reset_phase"] = "initial_phase_rad" in merged
    step["set_delta_omega"] = "delta_omega_rad_s" in merged
    step["label"] = step["label"] or f"step{index + 1}"
    return step


def from_dict(raw: Any) -> PlanConfig:
    """Validate a parsed plan; ConfigError with every problem found, one line each."""
    if not isinstance(raw, Mapping):
        raise ConfigError([f"a plan must be a mapping, got {type(raw).__name__}"])
    problems = [f"{k}: unknown key (known: {', '.join(TOP_LEVEL_KEYS)})" for k in raw if k not in TOP_LEVEL_KEYS]
    name = raw.get("name", "plan")
    if not (isinstance(name, str) and name and all(c.isalnum() or c in "-_." for c in name)):
        problems.append(f"name must be a non-empty word of letters, digits, '-', '_', '.', got {name!r}")
        name = "plan"
    run_raw = raw.get("run")
    run: RunConfig | None = None
    if not isinstance(run_raw, Mapping):
        problems.append("run: missing or not a mapping (a run description: mode, drive, spinners, sim, ...)")
    else:
        try:
            run = run_config.from_dict({**run_raw, "name": run_raw.get("name", name), "mode": mode_of(run_raw)})
        except ConfigError as exc:
            problems += [f"run.{p}" for p in exc.problems]
    defaults, found = section_values("defaults", raw.get("defaults"), STEP_PARAMS)
    problems += found
    if "gamma_g" in defaults and "displacement_mm" in defaults:
        problems.append("defaults: give gamma_g or displacement_mm, not both")
    suspenders, found = section_values("suspenders", raw.get("suspenders"), SUSPENDER_PARAMS)
    problems += found
    suspenders = {s.name: suspenders.get(s.name, s.default) for s in SUSPENDER_PARAMS}
    pictures, found = section_values("pictures", raw.get("pictures"), PICTURE_PARAMS)
    problems += found
    pictures = {s.name: pictures.get(s.name, s.default) for s in PICTURE_PARAMS}
    raw_steps = raw.get("steps")
    steps: list[dict[str, Any]] = []
    if not isinstance(raw_steps, list) or not raw_steps:
        problems.append("steps: missing or empty (a list of step mappings)")
    else:
        steps = [_step(i, defaults, s, problems) for i, s in enumerate(raw_steps)]
    if run is not None and len(run.description.get("spinners", [])) == 2:
        problems += _place(run, steps)
    labels = [s["label"] for s in steps]
    problems += [f"steps: label {lab!r} is used twice" for lab in sorted({x for x in labels if labels.count(x) > 1})]
    if run is not None:
        problems += _run_problems(run, steps)
    if problems:
        raise ConfigError(problems)
    return PlanConfig(name=name, run=run, steps=tuple(steps), suspenders=suspenders, raw=dict(raw),
                      pictures=pictures)


def _place(run: RunConfig, steps: list[dict[str, Any]]) -> list[str]:
    """Each step's ``positions_mm`` (its d_mm along the run's pair axis, about its midpoint), ``d_mm``,
    ``d_over_lambda`` (at its frequency), ``free_speeds_rad_s`` and ``delta_omega_rad_s``; problems where the
    arms would touch."""
    from spinner_sim.analysis import wavelength_mm
    from spinner_sim.run_section import model_config

    from spinner_sim import params as model_params

    (x1, y1), (x2, y2) = (s["position_mm"] for s in run.description["spinners"])
    run_d = math.hypot(x2 - x1, y2 - y1)
    ux, uy = (x2 - x1) / run_d, (y2 - y1) / run_d
    mx, my = (x1 + x2) / 2, (y1 + y2) / 2
    base = model_params.from_dict(model_config(run.description))
    w1, w2 = (s["free_speed_rad_s"] for s in run.description["spinners"])
    problems = []
    for i, s in enumerate(steps):
        if not s["set_delta_omega"]:
            s["delta_omega_rad_s"] = w2 - w1
        s["free_speeds_rad_s"] = [w1, w1 + s["delta_omega_rad_s"]]
        d = s["d_mm"] or run_d
        s["d_mm"] = d
        s["positions_mm"] = [(mx - ux * d / 2, my - uy * d / 2), (mx + ux * d / 2, my + uy * d / 2)]
        try:
            model_params.check_spacing([model_params.Spinner(position_mm=p, design=sp["design"])
                                        for p, sp in zip(s["positions_mm"], run.description["spinners"], strict=True)])
        except ValueError as exc:
            problems.append(f"steps[{i}].d_mm = {d:g}: {exc}")
        drive = model_params.Drive(frequency_hz=s["frequency_hz"], gamma_g=max(s.get("gamma_g", 1.0), 1e-6))
        s["d_over_lambda"] = d / wavelength_mm(base.replace(drive=drive))
    return problems


def _run_problems(run: RunConfig, steps: list[dict[str, Any]]) -> list[str]:
    problems = []
    if run.mode == "sim" and not run.sim_params.get("follow_shaker", True):
        problems.append("run.sim.follow_shaker must be true (the plan drives the simulated rig through the shaker)")
    if len(run.description.get("spinners", [])) != 2:
        problems.append("run.spinners: a plan measures a pair; give exactly two spinners")
    from shaker_bridge.node_params import PARAMS as SHAKER_PARAMS
    from shaker_bridge.safety import DEFAULT_TABLE, FaradayTable, SafetyCeiling

    shaker = {**{p.name: p.default for p in SHAKER_PARAMS}, **run.shaker_params}
    try:  # the shaker's own ceiling: min(user ceiling, margin x the fluid's Faraday threshold at f)
        ceiling = SafetyCeiling(FaradayTable.load(shaker["faraday_table_file"] or DEFAULT_TABLE), shaker["ceiling_g"],
                                shaker["margin"])
    except (OSError, ValueError):
        ceiling = None  # the run's own check names the table's problem
    rate_hz = run.sim_params.get("frame_rate_hz", 0.0)
    for i, s in enumerate(steps):
        if ceiling is not None and "gamma_g" in s:
            ok, reason = ceiling.check_setpoint(s["frequency_hz"], s["gamma_g"])
            if not ok:
                problems.append(f"steps[{i}]: gamma_g {s['gamma_g']:.3f} g at {s['frequency_hz']:g} Hz: {reason}")
        if s.get("measure") == "spin_down" and rate_hz < MIN_SPIN_DOWN_FRAME_RATE_HZ:
            problems.append(f"steps[{i}]: a spin_down needs camera.frame_rate_hz >= {MIN_SPIN_DOWN_FRAME_RATE_HZ:g} "
                            f"(tau_nu ~ 0.5 s), the run has {rate_hz:g} Hz")
    return problems


def load(path: Path) -> PlanConfig:
    """Read and validate a plan file; a bare name is looked up among the shipped plans."""
    path = Path(path)
    if not path.exists() and (plans_dir() / path.name).is_file():
        path = plans_dir() / path.name
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f"cannot read plan {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"plan {path} is not valid YAML: {exc}") from None
    run = raw.get("run") if isinstance(raw, Mapping) else None
    if isinstance(run, Mapping) and isinstance(run.get("rig"), str) and run["rig"]:
        # relative to the plan file; absolute in the stored plan.yaml (resume, calibration)
        raw["run"] = {**run, "rig": str((path.parent / run["rig"]).resolve())}
    return from_dict(raw or {})
