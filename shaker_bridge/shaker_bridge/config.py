"""Assemble a :class:`ControllerConfig` from plain settings (what the CLI and a ROS node expose).

Bad settings raise ValueError naming the setting and value.
"""

from __future__ import annotations

from pathlib import Path

from shaker_bridge.backends.base import ShakerBackend
from shaker_bridge.controller import ControllerConfig
from shaker_bridge.drive_map import DriveMap
from shaker_bridge.estimator import SensorCalibration
from shaker_bridge.faults import FaultLimits
from shaker_bridge.safety import DEFAULT_TABLE, FaradayTable, SafetyCeiling


def calibration_from_signed(sensitivity_v_per_g: tuple[float, float] | list[float]) -> SensorCalibration:
    """Two signed sensitivities (V/g; negative = sensor mounted or wired inverted)."""
    s = [float(x) for x in sensitivity_v_per_g]
    if len(s) != 2 or any(x == 0 for x in s):
        raise ValueError(f"calibration_v_per_g must be two non-zero numbers, got {sensitivity_v_per_g!r}")
    return SensorCalibration((abs(s[0]), abs(s[1])), (1 if s[0] > 0 else -1, 1 if s[1] > 0 else -1))


def build_config(
    backend: ShakerBackend,
    *,
    calibration_v_per_g: tuple[float, float] | None = None,
    drive_map_path: str | Path | None = None,
    faraday_table_path: str | Path = DEFAULT_TABLE,
    ceiling_g: float = 3.0,
    margin: float = 0.85,
    ramp_g_s: float = 0.2,
    heartbeat_timeout_s: float | None = None,
    **overrides,
) -> ControllerConfig:
    """Controller configuration for ``backend``.

    Defaults come from the backend (the sim: its commissioned, true calibration and the
    shipped sim drive map); the hardware needs both given explicitly. ``overrides`` go to
    :class:`ControllerConfig` (e.g. ``gain_exponent``, ``stop_s``).
    """
    if calibration_v_per_g is not None:
        calibration = calibration_from_signed(calibration_v_per_g)
    else:
        calibration = backend.commissioned_calibration()
        if calibration is None:
            raise ValueError("calibration_v_per_g is required for hardware backends (commissioned sensitivities)")
    drive_map_path = drive_map_path or backend.default_drive_map
    if drive_map_path is None:
        raise ValueError("drive_map_path is required for hardware backends (run a commissioning sweep)")
    if heartbeat_timeout_s is not None and not heartbeat_timeout_s > 0:
        raise ValueError(f"heartbeat_timeout_s must be > 0 or None, got {heartbeat_timeout_s!r}")
    return ControllerConfig(
        calibration=calibration,
        drive_map=DriveMap.load(drive_map_path),
        ceiling=SafetyCeiling(FaradayTable.load(faraday_table_path), ceiling_g, margin),
        limits=FaultLimits(heartbeat_timeout_s=heartbeat_timeout_s),
        ramp_g_s=ramp_g_s,
        **overrides,
    )
