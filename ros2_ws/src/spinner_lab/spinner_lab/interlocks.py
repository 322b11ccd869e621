"""A run's interlocks, ROS-free: what stops the drive and ends the run as failed, and why.

The run description's ``interlocks`` section switches them and sets their limits (the
defaults shown are a hardware run's; :meth:`InterlockSpec.for_mode`)::

    interlocks:
      shaker_fault: true         # the shaker reports FAULT
      tracker_lost_s: 5.0        # any spinner LOST for longer than this (wall s; null: off)
      foreign_publisher: true    # a node outside the run publishes on a recorded topic
      disk_free_min_mb: 500      # less free space than this where the session is written (null: off)

The run feeds observations in (:class:`Interlocks`' ``on_*`` methods, wall seconds since
the run started); the first one that trips is kept (:attr:`Interlocks.tripped`) and
returned. The run then stops the drive (``shaker/stop``), stops every node, records the
trip in the session and exits non-zero.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from spinner_common.status import ShakerControlState, SpinnerStatus

KEYS = ("shaker_fault", "tracker_lost_s", "foreign_publisher", "disk_free_min_mb")


@dataclass(frozen=True)
class InterlockSpec:
    """The ``interlocks`` section (None switches a limit off)."""

    shaker_fault: bool = True
    tracker_lost_s: float | None = 5.0
    foreign_publisher: bool = True
    disk_free_min_mb: float | None = 500.0

    @classmethod
    def for_mode(cls, mode: str) -> InterlockSpec:
        """The defaults: all on for hardware; in simulation only the shaker fault and the disk (a foreign
        publisher is flagged by the graph watch, exit status 3, and a simulated spinner has no one to hurt)."""
        return cls() if mode == "hardware" else cls(tracker_lost_s=None, foreign_publisher=False)

    @classmethod
    def from_section(cls, raw: Any, mode: str = "hardware") -> tuple[InterlockSpec, list[str]]:
        """The spec (the mode's defaults for keys not given) and every problem of a parsed ``interlocks``
        section (one line each)."""
        base = cls.for_mode(mode)
        if raw is None:
            return base, []
        if not isinstance(raw, Mapping):
            return base, [f"interlocks must be a mapping, got {raw!r}"]
        problems = [f"interlocks.{k}: unknown key (known: {', '.join(KEYS)})" for k in raw if k not in KEYS]
        values: dict[str, Any] = {}
        for key in ("shaker_fault", "foreign_publisher"):
            if key in raw:
                if isinstance(raw[key], bool):
                    values[key] = raw[key]
                else:
                    problems.append(f"interlocks.{key} must be true or false, got {raw[key]!r}")
        for key in ("tracker_lost_s", "disk_free_min_mb"):
            if key in raw:
                v = raw[key]
                if v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                 and v >= 0):
                    values[key] = None if v is None else float(v)
                else:
                    problems.append(f"interlocks.{key} must be a number >= 0 or null (off), got {v!r}")
        return dataclasses.replace(base, **values), problems

    def to_dict(self) -> dict[str, Any]:
        """YAML-ready."""
        return asdict(self)


@dataclass(frozen=True)
class Trip:
    """An interlock that tripped: which, why, and when (wall s since the run started)."""

    name: str
    reason: str
    t_s: float

    def to_dict(self) -> dict[str, Any]:
        """YAML-ready."""
        return asdict(self)


class Interlocks:
    """Observations in, the first trip out."""

    def __init__(self, spec: InterlockSpec) -> None:
        self.spec = spec
        self.tripped: Trip | None = None
        self._lost_since: dict[int, float] = {}

    def _trip(self, name: str, reason: str, t_s: float) -> Trip:
        if self.tripped is None:
            self.tripped = Trip(name, reason, t_s)
        return self.tripped

    def on_shaker_state(self, state: int, fault: str, fault_reason: str, t_s: float) -> Trip | None:
        """One shaker/state message."""
        if self.spec.shaker_fault and state == ShakerControlState.FAULT:
            return self._trip("shaker_fault", f"shaker FAULT {fault}: {fault_reason}", t_s)
        return None

    def on_spinner_statuses(self, statuses: Mapping[int, int], t_s: float) -> Trip | None:
        """The status of every spinner (id -> SpinnerStatus) in one spinners/state message."""
        limit = self.spec.tracker_lost_s
        if limit is None:
            return None
        for sid, status in statuses.items():
            if status == SpinnerStatus.LOST:
                since = self._lost_since.setdefault(sid, t_s)
                if t_s - since > limit:
                    return self._trip("tracker_lost", f"spinner {sid} LOST for {t_s - since:.1f} s "
                                      f"(limit {limit:g} s)", t_s)
            else:
                self._lost_since.pop(sid, None)
        return None

    def on_foreign_publisher(self, description: str, t_s: float) -> Trip | None:
        """A publisher on a recorded topic from a node that is not part of the run."""
        if self.spec.foreign_publisher:
            return self._trip("foreign_publisher", f"foreign publisher: {description}", t_s)
        return None

    def on_disk_free(self, free_bytes: int, t_s: float) -> Trip | None:
        """Free space where the session is written."""
        limit = self.spec.disk_free_min_mb
        if limit is not None and free_bytes < limit * 1e6:
            return self._trip("disk_nearly_full", f"{free_bytes / 1e6:.0f} MB free where the session is written "
                              f"(limit {limit:g} MB)", t_s)
        return None
