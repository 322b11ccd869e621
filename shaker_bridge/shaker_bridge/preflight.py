"""The DAQ's preflight items, without driving anything (ROS-free).

The DAQ opens (and says what it is), both accelerometers read a live sensor's noise
at rest and agree, no channel is open, and the commissioning file exists, fits this
DAQ and these sensitivities, is recent enough and covers the run's frequency.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.checks import CheckOptions, CheckResult
from spinner_common.params import ConfigError

from shaker_bridge.backends import DaqUnavailableError, backend_class, make_backend
from shaker_bridge.backends.base import BackendError, ShakerBackend
from shaker_bridge.commissioning import RestLimits
from shaker_bridge.commissioning_file import commissioning_problems, load_commissioning
from shaker_bridge.config import calibration_from_signed
from shaker_bridge.drive_map import DriveMap
from shaker_bridge.estimator import SensorCalibration
from shaker_bridge.run_section import shaker_parameters

DAQ_ITEMS = ("DAQ opens", "accelerometer sensitivities", "sensor 0 at rest", "sensor 1 at rest",
             "sensors agree at rest", "commissioning file", "commissioning fits this rig", "commissioning age",
             "drive map covers the run")


def checks(run: Mapping[str, Any], options: CheckOptions) -> list[CheckResult]:
    """The DAQ's items for run description ``run`` (entry point of ``spinner_lab.checks``): its shaker section
    as the node would read it (a problem there is one FAIL row)."""
    try:
        params = shaker_parameters(run)
    except ConfigError as exc:
        return [CheckResult("shaker settings", "-", False, "; ".join(exc.problems))]
    own = {s.name: params[s.name] for s in backend_class(params["backend"]).PARAMS if s.name in params}
    kwargs = {k: params[k] for k in ("sample_rate_hz", "block_s", "latency_blocks") if k in params}
    signed = params.get("calibration_v_per_g")
    return daq_preflight(params["backend"], {**kwargs, **own}, tuple(signed) if signed and any(signed) else None,
                         params.get("commissioning_file") or None, options.max_age_days,
                         params.get("frequency_hz"), options.rest_s)


def describe_device(info: dict[str, Any]) -> str:
    """One line naming a DAQ from its device_info."""
    parts = [str(info.get("backend", "?")), str(info.get("device", "")), str(info.get("product_type", "")),
             f"s/n {info['serial_num']}" if "serial_num" in info else "",
             f"seed {info['seed']}" if "seed" in info else ""]
    return " ".join(p for p in parts if p) + (" (simulated)" if info.get("simulated") else " (hardware)")


def _rest_samples(backend: ShakerBackend, calibration: SensorCalibration, rest_s: float) -> tuple[np.ndarray, bool]:
    """Zero drive for rest_s: calibrated samples (2, n) and whether open-channel detection fired."""
    backend.start()
    blocks, opened = [], False
    try:
        for _ in range(backend.latency_blocks + max(2, math.ceil(rest_s / backend.block_s))):
            blk = backend.exchange(np.zeros(backend.block_size))
            opened |= bool(blk.open_channel and any(blk.open_channel))
            blocks.append(calibration.to_g(blk.samples_v))
    finally:
        backend.close()
    return np.concatenate(blocks[backend.latency_blocks:], axis=1), opened


def daq_preflight(
    backend_name: str,
    backend_kwargs: dict[str, Any],
    calibration_v_per_g: tuple[float, float] | None,
    commissioning: str | Path | None,
    max_age_days: float | None,
    frequency_hz: float | None = None,
    rest_s: float = 1.0,
    rest: RestLimits | None = None,
) -> list[CheckResult]:
    """Every DAQ item (:data:`DAQ_ITEMS`) as a row; items that cannot be checked FAIL saying why."""
    rows: list[CheckResult] = []
    rest = rest or RestLimits()

    def skipped(items: tuple[str, ...], why: str) -> list[CheckResult]:
        return [CheckResult(i, "-", False, f"not checked: {why}") for i in items]

    try:
        # long blocks (two per rest_s) and one queued: reading zeros must not underflow on a busy machine
        backend = make_backend(backend_name, **{**backend_kwargs, "block_s": rest_s / 2, "latency_blocks": 1})
        info = backend.device_info()
    except (DaqUnavailableError, BackendError, ValueError, OSError) as exc:
        return [CheckResult("DAQ opens", backend_name, False, str(exc).splitlines()[0]),
                *skipped(DAQ_ITEMS[1:5], "the DAQ did not open"), *_commissioning_rows(
                    commissioning, None, calibration_v_per_g, max_age_days, frequency_hz)]
    rows.append(CheckResult("DAQ opens", describe_device(info), True, device={"role": "daq", **info}))
    signed = calibration_v_per_g
    known = backend.commissioned_calibration() if signed is None else None
    if known is not None:
        signed = tuple(s * g for s, g in zip(known.sensitivity_v_per_g, known.sign, strict=True))
    if signed is None:
        backend.close()
        rows.append(CheckResult("accelerometer sensitivities", "-", False, "not given (the sensors' certificates)"))
        rows += skipped(DAQ_ITEMS[2:5], "no sensitivities to read g with")
    else:
        calibration = calibration_from_signed(signed)
        rows.append(CheckResult("accelerometer sensitivities", f"{signed[0]:+.6g}, {signed[1]:+.6g} V/g", True))
        try:
            g, opened = _rest_samples(backend, calibration, rest_s)
        except BackendError as exc:
            rows += skipped(DAQ_ITEMS[2:5], f"reading the sensors failed: {exc}".splitlines()[0])
        else:
            rows += _rest_rows(g, opened, rest)
    if commissioning is None and backend.default_drive_map is not None:
        return rows + _default_map_rows(backend, frequency_hz)
    return rows + _commissioning_rows(commissioning, info, signed, max_age_days, frequency_hz)


def _default_map_rows(backend: ShakerBackend, frequency_hz: float | None) -> list[CheckResult]:
    """A backend with its own drive map (the simulated plant) needs no commissioning file."""
    m = DriveMap.load(backend.default_drive_map)
    note = f"none needed: the {type(backend).__name__}'s own drive map"
    covers = frequency_hz is None or m.covers(frequency_hz)
    return [CheckResult(DAQ_ITEMS[5], "-", True, note), CheckResult(DAQ_ITEMS[6], "-", True, note),
            CheckResult(DAQ_ITEMS[7], "-", True, note),
            CheckResult(DAQ_ITEMS[8], f"{m.f_hz[0]:g}..{m.f_hz[-1]:g} Hz" + (
                f", run at {frequency_hz:g} Hz" if frequency_hz is not None else ""), covers,
                "" if covers else "outside the map")]


def _rest_rows(g: np.ndarray, opened: bool, rest: RestLimits) -> list[CheckResult]:
    mean, rms = g.mean(axis=1), g.std(axis=1)
    rows = []
    for c in range(2):
        why = []
        if abs(mean[c]) > rest.max_mean_g:
            why.append(f"|mean| above {rest.max_mean_g:g} g")
        if rms[c] > rest.max_noise_g:
            why.append(f"noise above {rest.max_noise_g:g} g RMS")
        rows.append(CheckResult(f"sensor {c} at rest", f"noise {rms[c]:.3g} g RMS, mean {mean[c]:+.3g} g",
                                not why, "; ".join(why)))
    ratio = float(rms.min() / rms.max()) if rms.max() > 0 else 0.0
    why = []
    if ratio < rest.min_noise_ratio:
        why.append(f"sensor {int(np.argmin(rms))} is nearly silent: disconnected or dead?")
    if opened:
        why.append("the DAQ's open-channel detection fired")
    rows.append(CheckResult("sensors agree at rest", f"noise ratio {ratio:.2f} (limit {rest.min_noise_ratio:g})",
                            not why, "; ".join(why)))
    return rows


def _commissioning_rows(path: str | Path | None, info: dict[str, Any] | None, signed: tuple[float, float] | None,
                        max_age_days: float | None, frequency_hz: float | None) -> list[CheckResult]:
    items = DAQ_ITEMS[5:]
    if path is None:
        return [CheckResult(items[0], "-", False, "none given: run spinner-lab commission"),
                *[CheckResult(i, "-", False, "not checked: no commissioning file") for i in items[1:]]]
    try:
        c = load_commissioning(path)
    except ValueError as exc:
        return [CheckResult(items[0], str(path), False, str(exc)),
                *[CheckResult(i, "-", False, "not checked: no commissioning file") for i in items[1:]]]
    rows = [CheckResult(items[0], str(c.path), True)]
    fits = commissioning_problems(c, info, signed)
    rows.append(CheckResult(items[1], describe_device(c.daq), not fits and info is not None,
                            "; ".join(fits) if fits else ("" if info else "not checked: the DAQ did not open")))
    age = commissioning_problems(c, max_age_days=max_age_days)
    limit = f" (limit {max_age_days:g})" if max_age_days is not None else ""
    rows.append(CheckResult(items[2], f"{c.age_days():.1f} days{limit}", not age, "; ".join(age)))
    m = c.drive_map
    span = f"{m.f_hz[0]:g}..{m.f_hz[-1]:g} Hz"
    if frequency_hz is None:
        rows.append(CheckResult(items[3], span, True, "no run frequency given"))
    else:
        ok = m.covers(frequency_hz)
        rows.append(CheckResult(items[3], f"{span}, run at {frequency_hz:g} Hz", ok, "" if ok else "outside the map"))
    return rows
