"""The run description: one YAML file saying what a run is (validated, typed).

See ``data/default_run.yaml`` for the shipped default (the paper's reference case)
and every key. Units are in the key names; positions are lab-frame mm (x right,
y up, seen from above). Invalid values raise ValueError naming the key.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml

from spinner_lab.isolation import RosSpec, parse_ros_section

MODES = ("sim", "hardware")
SIM_OUTPUTS = ("camera", "model")
DESIGNS = ("main", "phase_lock", "phase_drift")


def default_run_path() -> Path:
    """The shipped default run description."""
    return Path(str(files("spinner_lab") / "data" / "default_run.yaml"))


def _num(key: str, value: Any, lo: float | None = None, hi: float | None = None, strict_lo: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{key} must be finite, got {value!r}")
    if lo is not None and (v < lo or (strict_lo and v == lo)):
        raise ValueError(f"{key} must be {'>' if strict_lo else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"{key} must be <= {hi}, got {v}")
    return v


@dataclass(frozen=True)
class SpinnerSpec:
    """One spinner: design, chirality (+1/-1), centre (mm), free speed (rad/s), initial angle (rad)."""

    design: str = "main"
    chirality: int = 1
    position_mm: tuple[float, float] = (0.0, 0.0)
    free_speed_rad_s: float = 0.19
    theta0_rad: float = 0.0


@dataclass(frozen=True)
class DriveSpec:
    """Shaker drive: frequency (Hz), peak acceleration set point (g), ramp rate (g/s)."""

    frequency_hz: float = 90.0
    gamma_g: float = 1.6
    ramp_g_s: float = 0.2


@dataclass(frozen=True)
class CameraSpec:
    """Rendered (sim) or real camera: size (px), scale (px/mm), rate (Hz), noise (DN), blur (px sigma)."""

    width_px: int = 1280
    height_px: int = 1024
    px_per_mm: float = 12.0
    frame_rate_hz: float = 3.0
    noise_dn: float = 5.0
    blur_px: float = 1.0
    compressed: str = "png"


@dataclass(frozen=True)
class RecordSpec:
    """What to record: 'all' topics or a list, minus ``exclude``."""

    topics: str | tuple[str, ...] = "all"
    exclude: tuple[str, ...] = ()


@dataclass(frozen=True)
class RunConfig:
    """A whole run. ``duration_s`` is simulated time in sim mode."""

    name: str = "run"
    mode: str = "sim"
    duration_s: float = 198.4
    settle_s: float = 0.0
    real_time_factor: float = 8.0
    drive: DriveSpec = field(default_factory=DriveSpec)
    spinners: tuple[SpinnerSpec, ...] = (SpinnerSpec(),)
    sim_output: str = "camera"
    follow_shaker: bool = True
    seed: int = 1
    camera: CameraSpec = field(default_factory=CameraSpec)
    record: RecordSpec = field(default_factory=RecordSpec)
    ros: RosSpec = field(default_factory=RosSpec)  # the run's ROS graph (spinner_lab.isolation)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (YAML-ready) in the file's layout."""
        d = asdict(self)
        d["sim"] = {"output": d.pop("sim_output"), "follow_shaker": d.pop("follow_shaker"), "seed": d.pop("seed")}
        d["spinners"] = [{**s, "position_mm": list(s["position_mm"])} for s in d["spinners"]]
        rec = d["record"]
        rec["topics"] = rec["topics"] if isinstance(rec["topics"], str) else list(rec["topics"])
        rec["exclude"] = list(rec["exclude"])
        d["ros"]["static_peers"] = list(d["ros"]["static_peers"])
        return d


def _spinner(i: int, raw: Any) -> SpinnerSpec:
    key = f"spinners[{i}]"
    if not isinstance(raw, dict):
        raise ValueError(f"{key} must be a mapping, got {raw!r}")
    unknown = set(raw) - {"design", "chirality", "position_mm", "free_speed_rad_s", "theta0_rad"}
    if unknown:
        raise ValueError(f"{key}: unknown keys {sorted(unknown)}")
    design = raw.get("design", "main")
    if design not in DESIGNS:
        raise ValueError(f"{key}.design must be one of {DESIGNS}, got {design!r}")
    chirality = raw.get("chirality", 1)
    if chirality not in (1, -1):
        raise ValueError(f"{key}.chirality must be +1 or -1, got {chirality!r}")
    pos = raw.get("position_mm", (0.0, 0.0))
    if not isinstance(pos, (list, tuple)) or len(pos) != 2:
        raise ValueError(f"{key}.position_mm must be [x, y] in mm, got {pos!r}")
    return SpinnerSpec(
        design=design,
        chirality=int(chirality),
        position_mm=(_num(f"{key}.position_mm[0]", pos[0]), _num(f"{key}.position_mm[1]", pos[1])),
        free_speed_rad_s=_num(f"{key}.free_speed_rad_s", raw.get("free_speed_rad_s", 0.19), -10.0, 10.0),
        theta0_rad=_num(f"{key}.theta0_rad", raw.get("theta0_rad", 0.0)),
    )


def _section(raw: dict, name: str, allowed: set[str]) -> dict:
    sec = raw.get(name) or {}
    if not isinstance(sec, dict):
        raise ValueError(f"{name} must be a mapping, got {sec!r}")
    unknown = set(sec) - allowed
    if unknown:
        raise ValueError(f"{name}: unknown keys {sorted(unknown)}")
    return sec


def from_dict(raw: dict[str, Any]) -> RunConfig:
    """Validate a parsed run description."""
    if not isinstance(raw, dict):
        raise ValueError(f"a run description must be a mapping, got {type(raw).__name__}")
    top = {"name", "mode", "duration_s", "settle_s", "real_time_factor", "drive", "spinners", "sim", "camera", "record",
           "ros"}
    unknown = set(raw) - top
    if unknown:
        raise ValueError(f"unknown keys {sorted(unknown)} (allowed: {sorted(top)})")
    mode = raw.get("mode", "sim")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    d = _section(raw, "drive", {"frequency_hz", "gamma_g", "ramp_g_s"})
    drive = DriveSpec(
        frequency_hz=_num("drive.frequency_hz", d.get("frequency_hz", 90.0), 0.0, 1000.0, strict_lo=True),
        gamma_g=_num("drive.gamma_g", d.get("gamma_g", 1.6), 0.0, 10.0),
        ramp_g_s=_num("drive.ramp_g_s", d.get("ramp_g_s", 0.2), 0.0, 10.0, strict_lo=True),
    )
    spinners_raw = raw.get("spinners") or [{}]
    if not isinstance(spinners_raw, list):
        raise ValueError("spinners must be a list")
    spinners = tuple(_spinner(i, s) for i, s in enumerate(spinners_raw))
    for i in range(len(spinners)):
        for j in range(i):
            (xi, yi), (xj, yj) = spinners[i].position_mm, spinners[j].position_mm
            if math.hypot(xi - xj, yi - yj) < 12.0:
                raise ValueError(f"spinners[{j}] and spinners[{i}] are closer than 12 mm: their arms would touch")
    s = _section(raw, "sim", {"output", "follow_shaker", "seed"})
    output = s.get("output", "camera")
    if output not in SIM_OUTPUTS:
        raise ValueError(f"sim.output must be one of {SIM_OUTPUTS}, got {output!r}")
    c = _section(raw, "camera", {"width_px", "height_px", "px_per_mm", "frame_rate_hz", "noise_dn", "blur_px",
                                 "compressed"})
    compressed = c.get("compressed", "png") or ""
    if compressed not in ("", "png"):
        raise ValueError(f"camera.compressed must be 'png' or empty, got {compressed!r}")
    camera = CameraSpec(
        width_px=int(_num("camera.width_px", c.get("width_px", 1280), 16, 8192)),
        height_px=int(_num("camera.height_px", c.get("height_px", 1024), 16, 8192)),
        px_per_mm=_num("camera.px_per_mm", c.get("px_per_mm", 12.0), 1.0, 100.0),
        frame_rate_hz=_num("camera.frame_rate_hz", c.get("frame_rate_hz", 3.0), 0.0, 200.0, strict_lo=True),
        noise_dn=_num("camera.noise_dn", c.get("noise_dn", 5.0), 0.0, 100.0),
        blur_px=_num("camera.blur_px", c.get("blur_px", 1.0), 0.0, 20.0),
        compressed=compressed,
    )
    r = _section(raw, "record", {"topics", "exclude"})
    topics = r.get("topics", "all")
    if topics != "all" and not (isinstance(topics, list) and all(isinstance(t, str) for t in topics)):
        raise ValueError(f"record.topics must be 'all' or a list of topic names, got {topics!r}")
    return RunConfig(
        name=str(raw.get("name", "run")),
        mode=mode,
        duration_s=_num("duration_s", raw.get("duration_s", 198.4), 0.0, 1e6, strict_lo=True),
        settle_s=_num("settle_s", raw.get("settle_s", 0.0), 0.0, 1e5),
        real_time_factor=_num("real_time_factor", raw.get("real_time_factor", 8.0), 0.0, 1000.0, strict_lo=True),
        drive=drive,
        spinners=spinners,
        sim_output=output,
        follow_shaker=bool(s.get("follow_shaker", True)),
        seed=int(_num("sim.seed", s.get("seed", 1), 0)),
        camera=camera,
        record=RecordSpec(topics=topics if topics == "all" else tuple(topics), exclude=tuple(r.get("exclude") or ())),
        ros=parse_ros_section(raw.get("ros")),
    )


def load(path: Path | None = None) -> RunConfig:
    """Read and validate a run description file (the shipped default when ``path`` is None)."""
    path = Path(path) if path else default_run_path()
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f"cannot read run description {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"run description {path} is not valid YAML: {exc}") from None
    return from_dict(raw or {})
