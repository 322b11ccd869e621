"""From session directories to catalogue rows (ROS-free): what each kind of session holds.

The directories stay the truth; this module only reads them:

- a run (``spinner-lab run``) or a plan attempt (``PLAN_DIR/attempt_<n>``): ``run.yaml`` (description,
  software version, devices, ROS domain), ``graph.yaml`` (foreign publishers), ``bag/metadata.yaml``
  (start, wall span, dropped messages; missing, or ``bag/recording.lock`` left behind: incomplete),
  ``analysis/summary.yaml`` (mode, mean phase, drift, tracker error, warnings), ``interlock.yaml``;
- a plan directory (``plan.yaml``): one step row per row of ``results.csv``, timed by the step's
  event in ``events.jsonl`` and attributed to the attempt running then;
- a commissioning directory (``commissioning.yaml``) and a camera calibration file (any YAML whose
  ``kind`` is the calibration's).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from ..isolation import GRAPH_RECORD
from ..report import REPORT_NAME
from ..session.metadata import METADATA_FILENAME, read_metadata_yaml
from ..session.paths import BAG_DIRNAME, LOCK_FILENAME, RUN_DESCRIPTION_FILENAME
from ..session.queued_writer import DROPPED_KEY
from .schema import COLUMN_NAMES, SESSION_COLUMNS, STEP_COLUMNS

ANALYSIS_DIR = "analysis"
SUMMARY_NAME = "summary.yaml"  # written by spinner_lab.analysis.outputs
INTERLOCK_NAME = "interlock.yaml"  # written by spinner_lab.run_interlocks.write_trip
PLAN_NAME = "plan.yaml"  # the plan directory's files (spinner_lab.plans.plan_cli, .outputs)
RESULTS_NAME = "results.csv"
EVENTS_NAME = "events.jsonl"
ATTEMPT_PREFIX = "attempt_"
COMMISSIONING_NAME = "commissioning.yaml"  # shaker_bridge.commissioning_file.FILE_NAME
COMMISSIONING_PICTURE = "commissioning.png"
KIND_PREFIX = "kind: spinner-lab "
"""The commissioning and calibration files name their kind near their top (found without parsing every YAML)."""
HEAD_BYTES = 512
READOUT_PREFIX = "step-"  # spinner_lab.plans.outputs.READOUT: the step's fields in the bluesky events


@dataclass
class Found:
    """What one path holds: session rows and, per plan directory (relative), its step rows."""

    sessions: list[dict[str, Any]] = field(default_factory=list)
    plans: dict[str, list[dict[str, Any]]] = field(default_factory=dict)


def utc_iso(epoch_s: float) -> str:
    """``2026-12-21T18:11:48Z`` for a Unix time in s."""
    return datetime.fromtimestamp(epoch_s, UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _epoch(iso: str | None) -> float | None:
    if not iso:
        return None
    try:
        when = datetime.fromisoformat(iso.replace("Z", "+00:00"))
    except ValueError:
        return None
    return (when if when.tzinfo else when.replace(tzinfo=UTC)).timestamp()


def _yaml(path: Path) -> dict[str, Any] | None:
    """A YAML mapping, or None when the file is missing or unreadable."""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None
    return doc if isinstance(doc, dict) else None


def _float(value: Any) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _rel(root: Path, path: Path) -> str:
    return Path(os.path.relpath(path, root)).as_posix()


def _now() -> str:
    return utc_iso(datetime.now(UTC).timestamp())


def _row(columns: tuple[str, ...], **values: Any) -> dict[str, Any]:
    unknown = set(values) - set(COLUMN_NAMES)
    if unknown:
        raise KeyError(f"not catalogue columns: {sorted(unknown)}")
    return {c: values.get(c) for c in columns} | {"indexed_utc": _now()}


def kind_of_yaml(path: Path) -> str | None:
    """``commissioning`` or ``camera calibration`` when the YAML file is one (by its ``kind``), else None."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(HEAD_BYTES).decode("utf-8", "replace")
    except OSError:
        return None
    if KIND_PREFIX not in head:
        return None
    from shaker_bridge.commissioning_file import KIND as COMMISSIONING_KIND
    from spinner_tracker.camera_calibration_file import KIND as CALIBRATION_KIND

    kind = (_yaml(path) or {}).get("kind")
    return {COMMISSIONING_KIND: "commissioning", CALIBRATION_KIND: "camera calibration"}.get(kind)


# --- runs and plan attempts -------------------------------------------------------------------------------
def _spinner_fields(run: dict[str, Any]) -> dict[str, Any]:
    spinners = [s for s in run.get("spinners") or [] if isinstance(s, dict)]
    d_mm = None
    if len(spinners) >= 2:
        try:
            (x1, y1), (x2, y2) = spinners[0]["position_mm"], spinners[1]["position_mm"]
            d_mm = math.hypot(float(x2) - float(x1), float(y2) - float(y1))
        except (KeyError, TypeError, ValueError):
            d_mm = None
    names = ",".join(f"{s.get('design', '?')}{int(s.get('chirality', 1)):+d}" for s in spinners)
    return {"n_spinners": len(spinners), "spinners": names or None, "d_mm": d_mm}


def run_mode(description: dict[str, Any]) -> str | None:
    """sim, hardware, or emulated (a hardware run with any emulated device), from a session's run.yaml."""
    mode = (description.get("run") or {}).get("mode")
    if mode == "hardware" and description.get("emulated_devices"):
        return "emulated"
    return mode


def _recording(session: Path) -> dict[str, Any]:
    bag = session / BAG_DIRNAME
    out: dict[str, Any] = {"state": "incomplete"}
    if not (bag / METADATA_FILENAME).is_file():
        return out
    try:
        meta = read_metadata_yaml(bag)
    except (ValueError, OSError):
        return out
    if meta.starting_time_ns > 0:
        out["start_time"] = utc_iso(meta.starting_time_ns * 1e-9)
        out["wall_s"] = meta.duration_ns * 1e-9
    try:
        out["dropped_messages"] = int(meta.custom_data.get(DROPPED_KEY, 0))
    except ValueError:
        out["dropped_messages"] = None
    if not (bag / LOCK_FILENAME).exists():
        out["state"] = "complete"
    return out


def _analysis(session: Path) -> dict[str, Any]:
    summary = _yaml(session / ANALYSIS_DIR / SUMMARY_NAME)
    if summary is None:
        return {}
    pair = next(iter(summary.get("pairs") or []), {}) or {}
    tracking = summary.get("tracking_error") or {}
    rms = [x for x in map(_float, tracking.get("rms_rad") or []) if x is not None]
    worst = [x for x in map(_float, tracking.get("max_abs_rad") or []) if x is not None]
    warnings = [str(w) for w in summary.get("warnings") or []]
    report = session / ANALYSIS_DIR / REPORT_NAME
    return {"mode": summary.get("mode", pair.get("mode")), "mean_phase_rad": _float(pair.get("mean_phase_rad")),
            "drift_rate_rad_s": _float(pair.get("drift_rate_rad_s")), "duration_s": _float(pair.get("duration_s")),
            "tracker_rms_rad": max(rms) if rms else None, "tracker_max_rad": max(worst) if worst else None,
            "n_warnings": len(warnings), "warnings": " | ".join(warnings) or None,
            "report": report if report.is_file() else None}


def read_run(root: Path, session: Path, kind: str) -> dict[str, Any]:
    """The row of a run or plan attempt session directory."""
    description = _yaml(session / RUN_DESCRIPTION_FILENAME) or {}
    run = description.get("run") or {}
    drive = run.get("drive") or {}
    rig = run.get("rig")
    graph = _yaml(session / GRAPH_RECORD)
    interlock = (_yaml(session / INTERLOCK_NAME) or {}).get("interlock") or {}
    values: dict[str, Any] = {
        "path": _rel(root, session), "kind": kind, "name": run.get("name"), "run_mode": run_mode(description),
        "rig": rig.get("name") if isinstance(rig, dict) else rig,
        "daq": ((description.get("devices") or {}).get("daq") or {}).get("backend"),
        "frequency_hz": _float(drive.get("frequency_hz")), "gamma_g": _float(drive.get("gamma_g")),
        "software_version": description.get("software_version"),
        "domain_id": (description.get("ros_graph") or {}).get("domain_id"),
        "graph_clean": None if graph is None else int(bool(graph.get("clean", not graph.get("foreign_publishers")))),
        "interlock": interlock.get("name"),
        "plan": _rel(root, session.parent) if kind == "plan attempt" else None,
        "duration_s": (_float(run.get("settle_s")) or 0.0) + (_float(run.get("duration_s")) or 0.0) or None,
        **_spinner_fields(run),
    }
    values.update(_recording(session))
    analysed = _analysis(session)
    if analysed.get("report") is not None:
        analysed["report"] = _rel(root, analysed["report"])
    values.update({k: v for k, v in analysed.items() if v is not None or k not in values})
    if kind == "run" and values["state"] == "complete" and not analysed and not values["interlock"]:
        values["state"] = "unanalysed"
    if values.get("start_time") is None:  # no finished recording: when run.yaml was written
        try:
            values["start_time"] = utc_iso((session / RUN_DESCRIPTION_FILENAME).stat().st_mtime)
        except OSError:
            pass
    return _row(SESSION_COLUMNS, **values)


# --- plans -------------------------------------------------------------------------------------------------
def _step_times(plan_dir: Path) -> dict[str, float]:
    """{label: Unix time its result was recorded} from the plan's bluesky events (the primary stream)."""
    times: dict[str, float] = {}
    try:
        lines = (plan_dir / EVENTS_NAME).read_text(encoding="utf-8").splitlines()
    except OSError:
        return times
    for line in lines:
        try:
            entry = json.loads(line)
            doc = entry["doc"]
            if entry["name"] == "event" and f"{READOUT_PREFIX}label" in doc["data"]:
                times[str(doc["data"][f"{READOUT_PREFIX}label"])] = float(doc["time"])
        except (ValueError, KeyError, TypeError):
            continue  # a line cut by a crash
    return times


def read_plan(root: Path, plan_dir: Path, attempts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The step rows of a plan directory; ``attempts``: its attempts' session rows (for time, mode, rig)."""
    plan = _yaml(plan_dir / PLAN_NAME) or {}
    try:
        with open(plan_dir / RESULTS_NAME, newline="", encoding="utf-8") as fh:
            results = list(csv.DictReader(fh))
    except OSError:
        return []
    times = _step_times(plan_dir)
    started = sorted((_epoch(a.get("start_time")) or 0.0, a) for a in attempts)
    rows = []
    for result in results:
        label = result.get("label")
        if not label:
            continue
        finished = times.get(label)
        attempt = None
        if finished is not None:  # attempts run one after the other: the last one started before the step ended
            attempt = next((a for t, a in reversed(started) if t <= finished), None)
        context = attempt or (started[-1][1] if len(started) == 1 else {})
        index = _float(result.get("index"))
        rows.append(_row(
            STEP_COLUMNS, path=_rel(root, plan_dir), name=plan.get("name"), state="complete",
            start_time=utc_iso(finished) if finished is not None else None,
            duration_s=_duration(result), **{k: context.get(k) for k in ("run_mode", "rig", "daq", "n_spinners",
                                                                      "spinners", "software_version")},
            attempt=attempt["path"] if attempt else None, step_index=None if index is None else int(index),
            step=label, measure=result.get("measure") or None,
            settled={"True": 1, "False": 0}.get(result.get("settled", "")),
            mode=result.get("mode") or None, result_json=json.dumps(result),
            **{k: _float(result.get(k)) for k in (
                "frequency_hz", "gamma_g", "d_mm", "mean_phase_rad", "drift_rate_rad_s", "displacement_mm",
                "initial_phase_rad", "d_over_lambda", "delta_omega_rad_s", "std_phase_rad", "final_phase_rad",
                "mean_speed_1_rad_s", "mean_speed_2_rad_s", "revolutions", "tau_nu_1_s", "tau_nu_2_s")}))
    return rows


def _duration(result: dict[str, str]) -> float | None:
    start, end = _float(result.get("t_start_s")), _float(result.get("t_end_s"))
    return end - start if start is not None and end is not None else None


# --- commissioning and camera calibration --------------------------------------------------------------------
def read_commissioning(root: Path, directory: Path) -> dict[str, Any]:
    """The row of a commissioning directory (``commissioning.yaml``)."""
    doc = _yaml(directory / COMMISSIONING_NAME) or {}
    daq = doc.get("daq") or {}
    picture = directory / COMMISSIONING_PICTURE
    when = _epoch(str(doc.get("date") or ""))
    return _row(SESSION_COLUMNS, path=_rel(root, directory), kind="commissioning", state="complete",
                name=daq.get("product_type") or daq.get("device"), daq=daq.get("backend"),
                start_time=utc_iso(when) if when is not None else None,
                gamma_g=_float((doc.get("settings") or {}).get("gamma_g")),
                report=_rel(root, picture) if picture.is_file() else None)


def read_calibration(root: Path, path: Path) -> dict[str, Any]:
    """The row of a camera calibration file."""
    doc = _yaml(path) or {}
    camera = doc.get("camera") or {}
    failed = [f"{c.get('item')}: {c.get('why') or c.get('value')}" for c in doc.get("checks") or []
              if isinstance(c, dict) and not c.get("ok", True)]
    picture = path.parent / str(doc.get("picture") or "")
    when = _epoch(str(doc.get("created_utc") or ""))
    return _row(SESSION_COLUMNS, path=_rel(root, path), kind="camera calibration", state="complete",
                name=camera.get("model") or camera.get("source"), start_time=utc_iso(when) if when else None,
                ok=None if "ok" not in doc else int(bool(doc["ok"])), n_warnings=len(failed),
                warnings=" | ".join(failed) or None,
                n_spinners=len(doc.get("spinners") or []) or None,
                report=_rel(root, picture) if doc.get("picture") and picture.is_file() else None)


# --- finding sessions --------------------------------------------------------------------------------------
def is_run_dir(path: Path) -> bool:
    return (path / RUN_DESCRIPTION_FILENAME).is_file()


def is_plan_dir(path: Path) -> bool:
    return (path / PLAN_NAME).is_file()


def session_dir_of(path: Path) -> Path:
    """The session a path names: itself, or the session directory above a bag directory or ``.mcap`` file."""
    path = Path(path)
    if path.suffix == ".mcap":
        path = path.parent
    if path.name == BAG_DIRNAME and is_run_dir(path.parent):
        return path.parent
    return path


def read_path(root: Path, path: Path) -> Found:
    """The rows of one session path (a run, an attempt, a plan directory and its attempts, a commissioning
    directory or file, a calibration file); nothing for a path that is none of them."""
    path = session_dir_of(path)
    found = Found()
    if path.is_file():
        kind = kind_of_yaml(path)
        if kind == "commissioning":
            found.sessions.append(read_commissioning(root, path.parent))
        elif kind == "camera calibration":
            found.sessions.append(read_calibration(root, path))
    elif is_plan_dir(path):
        attempts = [read_run(root, a, "plan attempt") for a in sorted(path.glob(f"{ATTEMPT_PREFIX}*"))
                    if is_run_dir(a)]
        found.sessions.extend(attempts)
        found.plans[_rel(root, path)] = read_plan(root, path, attempts)
    elif is_run_dir(path):
        if is_plan_dir(path.parent):  # an attempt: its plan's steps may have changed with it
            return read_path(root, path.parent)
        found.sessions.append(read_run(root, path, "run"))
    elif (path / COMMISSIONING_NAME).is_file() and kind_of_yaml(path / COMMISSIONING_NAME) == "commissioning":
        found.sessions.append(read_commissioning(root, path))
    return found


def walk(root: Path) -> Iterator[Path]:
    """Every session path under ``root``: run, plan and commissioning directories, calibration files (hidden
    directories and the insides of sessions are not searched)."""
    stack = [Path(root)]
    while stack:
        here = stack.pop()
        if is_plan_dir(here) or is_run_dir(here) or (here / COMMISSIONING_NAME).is_file():
            yield here
            if not is_plan_dir(here):
                continue
        try:
            entries = sorted(os.scandir(here), key=lambda e: e.name)
        except OSError:
            continue
        for entry in entries:
            if entry.name.startswith("."):
                continue
            if entry.is_dir(follow_symlinks=False):
                if not (is_plan_dir(here) and entry.name.startswith(ATTEMPT_PREFIX)):
                    stack.append(Path(entry.path))
            elif (entry.name.endswith(".yaml") and not is_plan_dir(here)
                  and kind_of_yaml(Path(entry.path)) == "camera calibration"):
                yield Path(entry.path)
