"""The shadow simulation offline: what the model predicted from each trial's first minute, against what happened.

For each record (a session, one trial of the authors' data) the frames are fed in time order to the live shadow's
core (:class:`spinner_sim.shadow.Shadow`: the free speeds fitted from the frames so far, the same integrator), and
from the frame at ``start_s`` (60 s) and at every later revolution it predicts the rest of the record. Each
prediction is judged the way the record is: the record up to the prediction's start followed by the prediction
is analysed by :func:`.pair.analyze_pair` (same smoothing window), and its mode compared with the observed
record's mode. The free speeds are fitted from the whole record so far for the authors' data, and for a
session over the window its run gave its shadow (``shadow.fit_window_s``, default 20 s), as the live shadow did.
ROS-free.

Records without per-spinner angles (the authors' bistability trials hold phi only): theta_1 is not recorded, so
it is taken as turning at the believed free speed, theta_1 = Omega t, and theta_2 = theta_1 + phi; the speeds of
such records, and of records without speeds, are the least-squares slope of the angles over the surrounding
``SPEED_WINDOW`` frames. The believed rig of the authors' data is the paper's reference (:class:`SimParams`
defaults: 90 Hz, 1.6 g, d = 28 mm, Omega = 0.19 rad/s, tau_nu = 0.53 s).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from spinner_common.phase import fold_phase, locked_mode
from spinner_sim.node_params import rig_params
from spinner_sim.params import SimParams
from spinner_sim.rig import HOLDING_SHAKER_STATE, DriveAssumption, measured_drive
from spinner_sim.shadow import Shadow, ShadowSettings, wrap_phase
from spinner_sim.shadow_params import defaults, shadow_parameters

from spinner_sim import run_section as sim_section

from ..run_config import session_description
from ..session import SessionReader, resolve_bag
from .authors_data import load_authors_data
from .pair import PairResult, PairSeries, analyze_pair
from .session import STATE_TOPIC, read_session_states
from .states import pair_from_states

SHAKER_TOPIC = "shaker/state"
SHAKER_TYPE = "spinner_interfaces/msg/ShakerState"

START_S = 60.0
"""The first prediction is made from the first minute of a record."""
SPEED_WINDOW = 7
"""Frames (centred, fewer at the ends) of the slope that stands for a record's missing speeds: 2.3 s at 3 fps."""


@dataclass(frozen=True)
class StartPrediction:
    """The prediction made at ``t0_s``: its mode and folded mean phase (the record so far plus the prediction,
    analysed as a record), whether it matched the observed mode, and phi's RMS error against what happened;
    ``persistence_mode``: the baseline without a model, the mode of the one-revolution mean phase at ``t0_s``."""

    t0_s: float
    mode: str
    mean_phase_rad: float
    correct: bool
    rms_rad: float
    free_speeds_rad_s: tuple[float, ...]
    fitted: bool
    persistence_mode: str


@dataclass(frozen=True)
class RecordShadow:
    """One record's shadow: the observed mode and the prediction from each start (the first at ``START_S``).

    ``earliest_correct_s``: the earliest start from which every later start's prediction was right (NaN: the
    last was wrong).
    """

    label: str
    observed: PairResult
    starts: tuple[StartPrediction, ...]
    cpu_s: float
    warnings: tuple[str, ...] = ()

    @property
    def first(self) -> StartPrediction:
        return self.starts[0]

    @property
    def earliest_correct_s(self) -> float:
        earliest = math.nan
        for s in reversed(self.starts):
            if not s.correct:
                break
            earliest = s.t0_s
        return earliest

    def summary(self) -> dict[str, Any]:
        return {"label": self.label, "observed_mode": self.observed.mode,
                "observed_mean_phase_rad": _num(self.observed.mean_phase_rad),
                "predicted_mode": self.first.mode, "predicted_mean_phase_rad": _num(self.first.mean_phase_rad),
                "correct": self.first.correct, "prediction_rms_rad": _num(self.first.rms_rad),
                "persistence_mode": self.first.persistence_mode,
                "earliest_correct_s": _num(self.earliest_correct_s),
                "starts": [{"t0_s": s.t0_s, "mode": s.mode, "correct": s.correct, "rms_rad": _num(s.rms_rad),
                            "free_speeds_rad_s": list(s.free_speeds_rad_s), "fitted": s.fitted}
                           for s in self.starts]}


@dataclass
class ShadowReport:
    """Every record's shadow; ``predicted``: how many first-minute predictions got the observed mode."""

    source: str
    records: list[RecordShadow] = field(default_factory=list)

    @property
    def predicted(self) -> int:
        return sum(r.first.correct for r in self.records)

    @property
    def persisted(self) -> int:
        """How many first-minute persistence baselines got the observed mode."""
        return sum(r.first.persistence_mode == r.observed.mode for r in self.records)

    def lines(self) -> list[str]:
        """One line per record (predicted and observed final mode) and ``predicted N of M``."""
        out = [f"{r.label}: predicted {r.first.mode} (mean phase {r.first.mean_phase_rad:.3f} rad) from the first "
               f"{r.first.t0_s:.0f} s, observed {r.observed.mode} ({r.observed.mean_phase_rad:.3f} rad): "
               f"{'right' if r.first.correct else 'wrong'}; right from {r.earliest_correct_s:.0f} s on; phi RMS "
               f"{r.first.rms_rad:.3f} rad"
               for r in self.records]
        n = len(self.records)
        return [*out, f"baseline without the model (the mode of the one-revolution mean phase at the start): "
                      f"{self.persisted} of {n}", f"predicted {self.predicted} of {n}"]

    def summary(self) -> dict[str, Any]:
        return {"source": self.source, "start_s": START_S, "predicted": self.predicted,
                "persistence_baseline": self.persisted,
                "records": len(self.records), "trials": [r.summary() for r in self.records]}


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def slope_speeds(t_s: np.ndarray, theta_rad: np.ndarray, window: int = SPEED_WINDOW) -> np.ndarray:
    """Least-squares slope of each column of ``theta_rad`` (T, N) over ``window`` frames centred on each, rad/s."""
    half = window // 2
    out = np.empty_like(theta_rad)
    for k in range(t_s.size):
        lo, hi = max(0, k - half), min(t_s.size, k + half + 1)
        tt = t_s[lo:hi] - t_s[lo:hi].mean()
        out[k] = tt @ (theta_rad[lo:hi] - theta_rad[lo:hi].mean(axis=0)) / (tt @ tt)
    return out


def record_states(series: PairSeries, believed_speed_rad_s: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(theta (T, 2), omega (T, 2), warnings) of a record, completed as the module's docstring says."""
    warnings = []
    theta = series.theta_rad
    if theta is None:
        theta_1 = believed_speed_rad_s * (series.t_s - series.t_s[0])
        theta = np.column_stack([theta_1, theta_1 + series.phi_rad])
        warnings.append(f"{series.label}: no per-spinner angles; theta_1 taken as {believed_speed_rad_s} rad/s x t")
    omega = series.omega_rad_s
    if omega is None or omega.shape[1] != 2 or series.theta_rad is None:
        omega = slope_speeds(series.t_s, theta)
    return theta, omega, warnings


def shadow_record(series: PairSeries, params: SimParams, assumption: DriveAssumption | None = None,
                  drive: list[tuple[float, float, float, bool]] | None = None, window: int | None = None,
                  start_s: float = START_S, method_torques: str = "direct",
                  fit_window_s: float | None = None) -> RecordShadow:
    """Predict ``series`` from its first ``start_s`` and every later revolution (see the module's docstring).

    ``params``: the believed rig (its drive is the steady drive of the whole record unless ``drive`` lists
    (t_s, frequency_hz, gamma_g, steady) changes on the record's clock); ``window``: the smoothing window of the
    observed record's analysis (None: one revolution); ``fit_window_s``: the free-speed fit's window (None: the
    whole record so far).
    """
    cpu = time.process_time()
    t = series.t_s
    if t[-1] - t[0] <= start_s:
        raise ValueError(f"{series.label}: {t[-1] - t[0]:.1f} s long, shorter than the first {start_s:.0f} s "
                         f"the prediction is made from")
    fps = 1.0 / series.dt_s
    believed = float(np.mean([abs(s.free_speed_rad_s) for s in params.spinners]))
    theta, omega, warnings = record_states(series, believed)
    observed = analyze_pair(series, window)
    window_s = float(t[-1] - t[0]) + 1.0 if fit_window_s is None else fit_window_s
    shadow = Shadow(params, assumption, ShadowSettings(frame_rate_hz=fps, fit_window_s=window_s), method_torques)
    changes = sorted(drive or [(t[0], params.drive.frequency_hz, params.drive.gamma_g, True)])
    revolution_s = 2.0 * math.pi / believed
    next_start = t[0] + start_s
    predictions = []
    for k in range(t.size):
        while changes and changes[0][0] <= t[k]:
            shadow.drive(*changes[0][1:])
            changes.pop(0)
        due = t[k] >= next_start - 0.5 / fps and t[-1] - t[k] >= 1.0 / fps
        step = shadow.measure(t[k], theta[k], omega[k], predict=due, horizon_s=t[-1] - t[k])
        if step.prediction is not None:
            predictions.append((k, step.prediction))
        if due:
            next_start = t[k] + revolution_s
    starts = []
    for k, p in predictions:
        phi = np.concatenate([series.phi_rad[: k + 1], p.phi_rad])
        n = min(phi.size, t.size)
        joined = analyze_pair(PairSeries(f"{series.label}@{t[k]:.0f}s", t[:n], phi[:n]), observed.window_samples)
        err = wrap_phase(series.phi_rad[k + 1: n] - phi[k + 1: n])
        starts.append(StartPrediction(float(t[k] - t[0]), joined.mode, joined.mean_phase_rad,
                                      joined.mode == observed.mode, float(np.sqrt(np.mean(err**2))),
                                      tuple(float(w) for w in p.free_speeds_rad_s), p.fitted,
                                      locked_mode(fold_phase(float(observed.phi_smooth_rad[k])))))
    if not starts:
        raise ValueError(f"{series.label}: no prediction was made (no drive?)")
    return RecordShadow(series.label, observed, tuple(starts), time.process_time() - cpu, tuple(warnings))


AUTHORS_SETS = ("bistability", "phaselock", "phasedrift")
"""The authors' data sets the shadow predicts (at the paper's reference drive; the amplitude-death trials are at
70 Hz with an acceleration the files do not give, so they are left out)."""


def shadow_authors_data(data_dir: Path) -> dict[str, ShadowReport]:
    """The shadow of every trial of the authors' data sets :data:`AUTHORS_SETS` (with their fitted windows)."""
    reports = {}
    for name, data in load_authors_data(data_dir).items():
        if name in AUTHORS_SETS:
            report = ShadowReport(str(data.source))
            report.records = [shadow_record(s, SimParams(), window=w) for s, w in zip(data.series, data.windows,
                                                                                        strict=True)]
            reports[name] = report
    return reports


def shadow_session(path: Path, pair: tuple[int, int] | None = None) -> ShadowReport:
    """The shadow of a recorded session: the believed rig and the shadow's settings from its run description (as
    the run read them: :mod:`spinner_sim.shadow_params`), the drive from its recorded ``shaker/state`` (else the
    description's)."""
    states, _, run_yaml, warnings = read_session_states(path)
    if run_yaml is None:
        raise ValueError(f"{path}: no run.yaml beside the recording: the rig the shadow believes is unknown")
    try:
        run = session_description(yaml.safe_load(run_yaml.read_text(encoding="utf-8")))
        run["spinners"] = sim_section.spinners_of(run)
        sim = sim_section.sim_parameters(run)
        own = shadow_parameters({**run, "shadow": {**(run.get("shadow") or {}), "enabled": True}}, sim)
        values = {**defaults(), **sim, **own}
        params = rig_params(values)
    except (OSError, yaml.YAMLError, ValueError) as exc:
        raise ValueError(f"{run_yaml}: no usable run description for the shadow: {exc}") from None
    series, stamps, _ = pair_from_states(states, None, STATE_TOPIC, warnings, pair)
    drive = [((ns - stamps[0]) / 1e9, f, g, hold) for ns, f, g, hold in read_drive(path, params.drive.frequency_hz)]
    record = shadow_record(series, params, DriveAssumption(values["gamma_ref_g"], values["free_speed_exponent"]),
                           drive or None, method_torques=values["method_torques"],
                           fit_window_s=values["fit_window_s"])
    record = dataclasses.replace(record, warnings=(*record.warnings, *warnings))
    return ShadowReport(str(path), [record])


def read_drive(path: Path, fallback_frequency_hz: float) -> list[tuple[int, float, float, bool]]:
    """(stamp ns, frequency Hz, acceleration g, holding) of every recorded ``shaker/state``
    (:func:`spinner_sim.rig.measured_drive`'s reading); [] when none is recorded."""
    reader = SessionReader(resolve_bag(path).bag)
    topics = [n for n, t in reader.topics().items() if n.rstrip("/").endswith(SHAKER_TOPIC) and t.type == SHAKER_TYPE]
    if not topics:
        return []
    out = []
    for m in reader.decoded_messages({min(topics, key=len)}):
        msg = m.message
        f, g = measured_drive(int(msg.state), bool(msg.measurement_valid), float(msg.frequency_hz),
                              float(msg.gamma_meas_g), fallback_frequency_hz)
        out.append((int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec), f, g,
                    int(msg.state) == HOLDING_SHAKER_STATE))
    return sorted(out)


def write_shadow(out_dir: Path, reports: dict[str, ShadowReport]) -> Path:
    """``out_dir/shadow.yaml``: every report's summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "shadow.yaml"
    path.write_text(yaml.safe_dump({name or "session": r.summary() for name, r in reports.items()}, sort_keys=False))
    return path


LEAD_S = 30.0
"""``prediction_rms_rad`` of a recorded shadow: the errors of predictions at most this far ahead (s)."""
PREDICTION_TOPIC = "shadow/prediction"
ERROR_TOPIC = "shadow/error"


@dataclass(frozen=True)
class RecordedShadow:
    """The live shadow's topics of a recording: every error entry (``t_s`` from the first prediction's stamp,
    ``lead_s``, ``error_rad``, ``diverged`` of its frame) and every prediction's outcome."""

    t_s: np.ndarray
    lead_s: np.ndarray
    error_rad: np.ndarray
    diverged: np.ndarray
    predictions: list[dict[str, Any]]

    def summary(self) -> dict[str, Any]:
        """``summary.yaml``'s ``shadow``: ``prediction_rms_rad`` is the RMS of measured minus predicted phi at
        leads up to ``lead_s`` (30 s, or the horizon if shorter) for the frames after the first revolution
        (at the last prediction's mean free speed) from the first prediction; ``diverged_frames`` counts the
        frames flagged as diverged after that first revolution."""
        last = self.predictions[-1]
        horizon = round(max(p["horizon_s"] for p in self.predictions), 6)
        lead = min(LEAD_S, horizon)
        speed = float(np.mean(np.abs(last["free_speeds_rad_s"])))
        revolution = 2.0 * math.pi / speed if speed > 0 else 0.0
        used = (self.lead_s <= lead + 1e-6) & (self.t_s >= revolution)
        err = self.error_rad[used]
        return {"horizon_s": horizon, "lead_s": lead, "predictions": len(self.predictions),
                "prediction_rms_rad": _num(float(np.sqrt(np.mean(err**2)))) if err.size else None,
                "prediction_max_abs_rad": _num(float(np.max(np.abs(err)))) if err.size else None,
                "compared": int(err.size),
                "prediction_rms_all_leads_rad": _num(float(np.sqrt(np.mean(self.error_rad**2)))),
                "diverged_frames": int(np.unique(self.t_s[self.diverged & (self.t_s >= revolution)]).size),
                "final_mode": last["mode"], "final_mean_phase_rad": _num(last["mean_phase_rad"]),
                "final_time_to_lock_s": _num(last["time_to_lock_s"]),
                "free_speeds_rad_s": [float(w) for w in last["free_speeds_rad_s"]], "fitted": last["fitted"],
                "cpu_s_per_prediction": float(np.mean([p["cpu_s"] for p in self.predictions]))}


def recorded_shadow(path: Path) -> RecordedShadow | None:
    """The live shadow's recorded topics of a session (None when it recorded no prediction)."""
    reader = SessionReader(resolve_bag(path).bag)
    names = {n.rstrip("/").lstrip("/"): n for n in reader.topics()}
    wanted = {names[t]: t for t in (PREDICTION_TOPIC, ERROR_TOPIC) if t in names}
    if PREDICTION_TOPIC not in wanted.values():
        return None
    predictions, errors = [], []
    try:
        messages = list(reader.decoded_messages(set(wanted)))
    except (OSError, ValueError, EOFError):  # a damaged recording: the session's analysis reports it
        return None
    for m in messages:
        msg = m.message
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        if wanted[m.topic] == PREDICTION_TOPIC:
            predictions.append({"stamp_ns": stamp, "horizon_s": float(msg.horizon_s), "mode": str(msg.mode_name),
                                "mean_phase_rad": float(msg.mean_phase_rad),
                                "time_to_lock_s": float(msg.time_to_lock_s), "fitted": bool(msg.fitted),
                                "free_speeds_rad_s": [float(w) for w in msg.free_speeds_rad_s],
                                "cpu_s": float(msg.cpu_s)})
        else:
            errors += [(stamp, float(lead), float(e), bool(msg.diverged)) for lead, e in zip(msg.lead_s, msg.error_rad,
                                                                                              strict=True)]
    if not predictions:
        return None
    predictions.sort(key=lambda p: p["stamp_ns"])
    t0 = predictions[0]["stamp_ns"]
    rows = np.array(sorted(errors), dtype=float).reshape(-1, 4)
    return RecordedShadow((rows[:, 0] - t0) / 1e9, rows[:, 1], rows[:, 2], rows[:, 3].astype(bool), predictions)
