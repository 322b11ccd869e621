"""Controller states. FAULT is latched: only ``reset_fault`` leaves it (to IDLE)."""

from __future__ import annotations

from enum import StrEnum


class ShakerState(StrEnum):
    """IDLE: no drive. RAMPING: moving to / converging on a set point. HOLDING: at the set point
    within tolerance. STOPPING: normal ramp to zero. FAULT: drive forced to zero, latched."""

    IDLE = "IDLE"
    RAMPING = "RAMPING"
    HOLDING = "HOLDING"
    STOPPING = "STOPPING"
    FAULT = "FAULT"
