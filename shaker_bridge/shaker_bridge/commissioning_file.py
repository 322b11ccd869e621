"""The commissioning file: what a sweep measured, on which devices, with which sensitivities, when (ROS-free).

A directory holds ``commissioning.yaml`` (this record), ``drive_map.csv`` (the map the
controller loads, :class:`~shaker_bridge.drive_map.DriveMap`) and ``commissioning.png``.
:func:`commissioning_problems` says why a file does not fit a rig (other DAQ, other
sensitivities, too old); the preflight check and the shaker node both use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from shaker_bridge.commissioning import CommissionResult, CommissionSettings
from shaker_bridge.drive_map import DriveMap

KIND = "spinner-lab commissioning"
FORMAT_VERSION = 1
FILE_NAME = "commissioning.yaml"
MAP_NAME = "drive_map.csv"
IDENTITY_KEYS = ("backend", "product_type", "serial_num", "seed")
"""Device-info keys that identify a DAQ (compared when both sides have them; the device *name* may change)."""
SENSITIVITY_RTOL = 1e-6


@dataclass(frozen=True)
class Commissioning:
    """A loaded commissioning file: its path, date (UTC), DAQ identity, signed sensitivities (V/g), the map."""

    path: Path
    date: datetime
    daq: dict[str, Any]
    sensitivity_v_per_g: tuple[float, float]
    sensor_ids: tuple[str, str]
    fluid: Any
    sample_rate_hz: float
    drive_map: DriveMap
    drive_map_path: Path

    def age_days(self, now: datetime | None = None) -> float:
        """Days since the sweep."""
        return ((now or datetime.now(UTC)) - self.date).total_seconds() / 86400.0


def write_commissioning(
    directory: Path,
    result: CommissionResult,
    settings: CommissionSettings,
    daq: dict[str, Any],
    sensitivity_v_per_g: tuple[float, float],
    sample_rate_hz: float,
    sensor_ids: tuple[str, str] = ("", ""),
    fluid: Any = None,
    date: datetime | None = None,
) -> Path:
    """Write commissioning.yaml and drive_map.csv into ``directory``; returns the YAML's path."""
    directory.mkdir(parents=True, exist_ok=True)
    when = (date or datetime.now(UTC)).astimezone(UTC)
    result.drive_map().save(directory / MAP_NAME, f"Drive per g measured by spinner-lab commission on "
                                                  f"{when.isoformat(timespec='seconds')}, DAQ {daq}.")
    record = {
        "kind": KIND,
        "format_version": FORMAT_VERSION,
        "date": when.isoformat(timespec="seconds"),
        "daq": dict(daq),
        "accelerometers": {"sensitivity_v_per_g": [float(s) for s in sensitivity_v_per_g],
                           "ids": [str(i) for i in sensor_ids]},
        "sample_rate_hz": float(sample_rate_hz),
        "fluid": fluid,
        "drive_map_file": MAP_NAME,
        "settings": {"f_hz": [float(f) for f in settings.f_hz], "gamma_g": settings.gamma_g,
                     "probe_drive_v": settings.probe_drive_v, "max_drive_v": settings.max_drive_v,
                     "ramp_s": settings.ramp_s, "settle_s": settings.settle_s, "measure_s": settings.measure_s,
                     "rest_s": settings.rest_s},
        **result.to_dict(),
    }
    path = directory / FILE_NAME
    path.write_text(yaml.safe_dump(record, sort_keys=False))
    return path


def load_commissioning(path: str | Path) -> Commissioning:
    """Read a commissioning file (its directory, or the YAML itself); ValueError saying what is wrong."""
    p = Path(path)
    if p.is_dir():
        p = p / FILE_NAME
    try:
        raw = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ValueError(f"cannot read commissioning file {p}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"commissioning file {p} is not valid YAML: {exc}") from None
    if not isinstance(raw, dict) or raw.get("kind") != KIND:
        raise ValueError(f"{p} is not a commissioning file (kind: {KIND!r} missing)")
    try:
        date = datetime.fromisoformat(raw["date"])
        sens = tuple(float(s) for s in raw["accelerometers"]["sensitivity_v_per_g"])
        ids = tuple(str(i) for i in raw["accelerometers"].get("ids", ["", ""]))
        map_path = (p.parent / raw["drive_map_file"]).resolve()
        return Commissioning(path=p, date=date if date.tzinfo else date.replace(tzinfo=UTC), daq=dict(raw["daq"]),
                             sensitivity_v_per_g=(sens[0], sens[1]), sensor_ids=(ids[0], ids[1]),
                             fluid=raw.get("fluid"), sample_rate_hz=float(raw["sample_rate_hz"]),
                             drive_map=DriveMap.load(map_path), drive_map_path=map_path)
    except (KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"commissioning file {p}: missing or malformed {exc}") from None
    except OSError as exc:
        raise ValueError(f"commissioning file {p}: its drive map cannot be read ({exc.strerror})") from None


def commissioning_problems(
    c: Commissioning,
    daq: dict[str, Any] | None = None,
    sensitivity_v_per_g: tuple[float, float] | None = None,
    max_age_days: float | None = None,
    now: datetime | None = None,
) -> list[str]:
    """Why commissioning ``c`` does not fit this rig: other DAQ identity, other sensitivities, too old."""
    problems = []
    if daq is not None:
        for key in IDENTITY_KEYS:
            if key in daq and key in c.daq and str(daq[key]) != str(c.daq[key]):
                problems.append(f"commissioned on {key} {c.daq[key]!r}, this DAQ has {daq[key]!r}")
    if sensitivity_v_per_g is not None:
        for i, (a, b) in enumerate(zip(c.sensitivity_v_per_g, sensitivity_v_per_g, strict=True)):
            if not math.isclose(a, b, rel_tol=SENSITIVITY_RTOL):
                problems.append(f"commissioned with sensor {i} at {a:+.6g} V/g, the rig says {b:+.6g} V/g")
    if max_age_days is not None and c.age_days(now) > max_age_days:
        problems.append(f"commissioned {c.age_days(now):.1f} days ago ({c.date.date()}), limit {max_age_days:g} days")
    return problems
