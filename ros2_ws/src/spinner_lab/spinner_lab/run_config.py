"""The run description: one YAML file saying what a run is, validated before anything starts.

See ``data/default_run.yaml`` for the shipped default (the paper's reference case) and
every key. Units are in the key names; positions are lab-frame mm (x right, y up, seen
from above). The run owns the top-level keys ``name``, ``mode``, ``duration_s``,
``settle_s``, ``record`` and ``ros`` (the run's ROS graph: :mod:`spinner_lab.isolation`);
every other section belongs to the node package that reads
it, which turns it into its node's parameters and checks them against the ParamSpecs the
node declares (``<package>.run_section``):

- ``drive``, ``shaker``: :func:`shaker_bridge.run_section.shaker_parameters`
- ``spinners``, ``sim``, ``camera``, ``real_time_factor``: :func:`spinner_sim.run_section.sim_parameters`
- ``tracker``: :func:`spinner_tracker.run_section.tracker_parameters`
- ``shadow``: :func:`spinner_sim.shadow_params.shadow_parameters` (the shadow simulation, off unless enabled)

The run also owns ``rig`` (the path of a rig description, :mod:`spinner_common.rig`,
relative to the run description: its ``shaker``, ``camera``, ``tracker`` and ``sim`` sections
are the base of the run's, the ``sim`` one holding what the calibration plans measured, e.g.
``tau_nu_s``; its ``name`` and ``fluid`` are recorded), ``fluid`` and
``interlocks`` (:mod:`spinner_lab.interlocks`).

An invalid description raises :class:`~spinner_common.params.ConfigError` holding every
problem found, one line each (key, value and range). A session's ``run.yaml`` (written by
``spinner-lab run``) holds the description under ``run``; read it with :func:`spinners_of`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml
from spinner_common.params import ConfigError, ParamSpec, checked_value
from spinner_common.rig import apply_rig, fluid_problems
from spinner_sim.node_params import PARAMS as SIM_PARAMS
from spinner_sim.node_params import camera_realism
from spinner_sim.outlines import outline_file

from shaker_bridge import run_section as shaker_section
from spinner_lab.interlocks import InterlockSpec
from spinner_lab.isolation import RosSpec, parse_ros_section
from spinner_lab.live.view_spec import ViewSpec
from spinner_sim import run_section as sim_section
from spinner_sim import shadow_params as shadow_section
from spinner_tracker import run_section as tracker_section

MODES = ("sim", "hardware")

RUN_PARAMS = (
    ParamSpec("name", "run", "name of the run (in the session directory's name)"),
    ParamSpec("mode", "sim", "sim: the simulated rig; hardware: the real one", choices=MODES),
    ParamSpec("duration_s", 198.4, "length of the hold: simulated s in sim mode, wall s on hardware", 0.001, 1e6),
    ParamSpec("settle_s", 0.0, "extra seconds before duration_s starts counting (the shaker's ramp)", 0.0, 1e5),
)
"""The run's own top-level keys (besides ``record``)."""

NODE_SECTIONS = (*shaker_section.SECTIONS, *sim_section.SECTIONS, *tracker_section.SECTIONS, *shadow_section.SECTIONS)
RIG_SECTIONS = ("shaker", "camera", "tracker", "sim")
"""The sections a rig description may hold (besides its name and fluid)."""
RUN_OWNED = ("rig", "fluid", "interlocks")
TOP_LEVEL_KEYS = (*(p.name for p in RUN_PARAMS), "record", "ros", "view", *RUN_OWNED, *NODE_SECTIONS)


def default_run_path() -> Path:
    """The shipped default run description."""
    return Path(str(files("spinner_lab") / "data" / "default_run.yaml"))


@dataclass(frozen=True)
class RecordSpec:
    """What to record: 'all' topics or a list, minus the topics matching ``exclude`` (regular expressions)."""

    topics: str | tuple[str, ...] = "all"
    exclude: tuple[str, ...] = ()

    def records(self, topic: str) -> bool:
        """Whether the recorder records ``topic`` (absolute name): the recorder's own selection rule."""
        if self.topics != "all":
            return topic in {t if t.startswith("/") else f"/{t}" for t in self.topics}
        return not any(re.search(pattern, topic) for pattern in self.exclude if pattern)


@dataclass(frozen=True)
class RunConfig:
    """A whole, validated run: its own settings, the description and every node's parameters.

    ``description`` is the run description as given, with every spinner's keys filled in;
    ``shaker_params``, ``sim_params`` and ``tracker_params`` are the node packages' reading
    of it (the nodes a run starts depend on ``mode`` and the simulator's ``output_mode``).
    """

    name: str = "run"
    mode: str = "sim"
    duration_s: float = 198.4
    settle_s: float = 0.0
    record: RecordSpec = field(default_factory=RecordSpec)
    interlocks: InterlockSpec = field(default_factory=InterlockSpec)
    description: dict[str, Any] = field(default_factory=dict)
    shaker_params: dict[str, Any] = field(default_factory=dict)
    sim_params: dict[str, Any] = field(default_factory=dict)
    tracker_params: dict[str, Any] = field(default_factory=dict)
    shadow_params: dict[str, Any] = field(default_factory=dict)
    ros: RosSpec = field(default_factory=RosSpec)
    view: ViewSpec = field(default_factory=ViewSpec)

    @property
    def measures_frames(self) -> bool:
        """Whether the tracker runs: on hardware, and in simulation with rendered camera frames."""
        return self.mode != "sim" or self.sim_params["output_mode"] == "camera"

    def to_dict(self) -> dict[str, Any]:
        """The description as a plain nested dict (YAML-ready), the run's own keys filled in."""
        rec = self.record
        return {"name": self.name, "mode": self.mode, "duration_s": self.duration_s, "settle_s": self.settle_s,
                **self.description,
                "record": {"topics": rec.topics if isinstance(rec.topics, str) else list(rec.topics),
                           "exclude": list(rec.exclude)},
                "ros": {"domain_id": self.ros.domain_id, "discovery_range": self.ros.discovery_range,
                        "static_peers": list(self.ros.static_peers)},
                "view": {"enabled": self.view.enabled, "host": self.view.host, "port": self.view.port}}


def _record(raw: Any, problems: list[str]) -> RecordSpec:
    if raw is None:
        return RecordSpec()
    if not isinstance(raw, Mapping):
        problems.append(f"record must be a mapping, got {raw!r}")
        return RecordSpec()
    for key in set(raw) - {"topics", "exclude"}:
        problems.append(f"record.{key}: unknown key (known: exclude, topics)")
    topics = raw.get("topics", "all")
    if topics != "all" and not (isinstance(topics, list) and all(isinstance(t, str) for t in topics)):
        problems.append(f"record.topics must be 'all' or a list of topic names, got {topics!r}")
        topics = "all"
    exclude = raw.get("exclude") or []
    if not (isinstance(exclude, list) and all(isinstance(t, str) for t in exclude)):
        problems.append(f"record.exclude must be a list of regular expressions, got {exclude!r}")
        exclude = []
    for pattern in exclude:
        try:
            re.compile(pattern)
        except re.error as exc:
            problems.append(f"record.exclude: {pattern!r} is not a regular expression ({exc})")
    return RecordSpec(topics=topics if topics == "all" else tuple(topics), exclude=tuple(exclude))


def from_dict(raw: Any, base_dir: Path | None = None) -> RunConfig:
    """Validate a parsed run description; ConfigError with every problem found, one line each.

    A ``rig`` path is read relative to ``base_dir`` (default: the working directory).
    """
    if not isinstance(raw, Mapping):
        raise ConfigError([f"a run description must be a mapping, got {type(raw).__name__}"])
    try:
        raw = apply_rig(raw, base_dir or Path.cwd(), RIG_SECTIONS)
    except ValueError as exc:
        raise ConfigError([f"rig: {exc}"]) from None
    problems = [f"{key}: unknown key (known: {', '.join(TOP_LEVEL_KEYS)})" for key in raw if key not in TOP_LEVEL_KEYS]
    own: dict[str, Any] = {}
    for spec in RUN_PARAMS:
        value, problem = checked_value(spec, raw.get(spec.name, spec.default), spec.name)
        problems += [problem] if problem else []
        own[spec.name] = spec.default if problem else value
    record = _record(raw.get("record"), problems)
    interlocks, found = InterlockSpec.from_section(raw.get("interlocks"), own["mode"])
    problems += found + fluid_problems(raw.get("fluid"))
    try:
        ros = parse_ros_section(raw.get("ros"))
    except ValueError as exc:
        problems.append(str(exc))
        ros = RosSpec()
    try:
        view = ViewSpec.from_dict(raw.get("view"))
    except ValueError as exc:
        problems.append(str(exc))
        view = ViewSpec()
    description = {k: v for k, v in raw.items() if k in NODE_SECTIONS or k in RUN_OWNED}
    description["interlocks"] = interlocks.to_dict()
    try:
        description["spinners"] = sim_section.spinners_of(raw)
    except ConfigError as exc:
        problems += exc.problems
        description["spinners"] = []
    checked = {**description, "mode": own["mode"]}
    node_params: dict[str, dict[str, Any]] = {}
    for name, reader in (("shaker", shaker_section.shaker_parameters), ("sim", sim_section.sim_parameters),
                         ("tracker", tracker_section.tracker_parameters)):
        try:
            node_params[name] = reader(checked)
        except ConfigError as exc:
            problems += exc.problems
    try:
        node_params["shadow"] = shadow_section.shadow_parameters(checked, node_params.get("sim", {}))
    except ConfigError as exc:
        problems += exc.problems
    if own["mode"] == "hardware" and "tracker" in node_params:  # the designs' outlines: the tracker's reference
        node_params["tracker"]["outline_paths"] = [str(outline_file(s["design"])) for s in description["spinners"]]
    if own["mode"] == "sim" and {"tracker", "sim"} <= set(node_params):
        node_params["tracker"] = _with_simulated_lamp(node_params["tracker"], node_params["sim"])
    if problems:
        raise ConfigError(problems)
    return RunConfig(name=own["name"], mode=own["mode"], duration_s=own["duration_s"], settle_s=own["settle_s"],
                     record=record, interlocks=interlocks, description=description,
                     shaker_params=node_params["shaker"], sim_params=node_params["sim"],
                     tracker_params=node_params["tracker"], shadow_params=node_params["shadow"], ros=ros, view=view)


def _with_simulated_lamp(tracker: dict[str, Any], sim: dict[str, Any]) -> dict[str, Any]:
    """The tracker's parameters given the rendered lamp's direction, as a camera calibration gives the rig's
    (``calibrate-camera``): the simulated equivalent of a calibrated set-up. A tracker section that sets
    ``lamp_known`` itself keeps its own."""
    if "lamp_known" in tracker:
        return tracker
    realism = camera_realism({**{p.name: p.default for p in SIM_PARAMS}, **sim}, set(sim))
    return {**tracker, "lamp_known": True, "lamp_azimuth_deg": float(realism.lamp_azimuth_deg)}


def load(path: Path | None = None) -> RunConfig:
    """Read and validate a run description file (the shipped default when ``path`` is None)."""
    path = Path(path) if path else default_run_path()
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f"cannot read run description {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"run description {path} is not valid YAML: {exc}") from None
    return from_dict(raw or {}, path.parent)


def session_description(run_yaml: Mapping[str, Any]) -> dict[str, Any]:
    """The run description of a session's ``run.yaml`` (parsed): its ``run`` mapping.

    The one schema ``spinner-lab run`` writes: ``{software_version, python, run: <description>}``.
    """
    run = run_yaml.get("run") if isinstance(run_yaml, Mapping) else None
    if not isinstance(run, Mapping):
        raise ValueError("not a session's run.yaml: no 'run' mapping (the run description)")
    return dict(run)


def spinners_of(run_yaml: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The spinners of a session's ``run.yaml`` (parsed), each with every key: ``design``,
    ``chirality``, ``position_mm`` [x, y], ``free_speed_rad_s``, ``theta0_rad``.

    ValueError (ConfigError) if the file is not a session's run.yaml or its spinners are invalid.
    """
    return sim_section.spinners_of(session_description(run_yaml))
