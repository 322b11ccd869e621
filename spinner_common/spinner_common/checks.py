"""Preflight checks, ROS-free: one result row per item, and how packages contribute their items.

``spinner-lab check`` (and a hardware run before it starts) calls every function
registered in the entry-point group :data:`CHECKS_GROUP`; each takes the run
description (a parsed mapping, the rig's sections merged in) and the
:class:`CheckOptions`, and returns :class:`CheckResult` rows. A package adds items
with one function and one line in its ``setup.py``::

    entry_points={"spinner_lab.checks": ["daq = shaker_bridge.preflight:checks"]}
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CHECKS_GROUP = "spinner_lab.checks"


@dataclass(frozen=True)
class CheckOptions:
    """What every check may use: the largest age (days) of calibration files, the directory relative paths
    of the description are resolved against, and how long to listen to sensors at rest (s)."""

    max_age_days: float | None = 30.0
    base_dir: Path = Path()
    rest_s: float = 1.0


@dataclass(frozen=True)
class CheckResult:
    """One row: the item checked, the value found, whether it is fine, and why not (or a note).

    A row that opened a device carries what identifies it (``device``: its ``role``, e.g.
    ``daq`` or ``camera``, and ``simulated``: True unless real hardware), for the session.
    """

    item: str
    value: str
    ok: bool
    why: str = ""
    device: Mapping[str, Any] | None = None


def format_table(rows: list[CheckResult]) -> str:
    """The rows as an aligned text table: item, value, OK/FAIL, why."""
    head = ("item", "value", "result", "why")
    body = [(r.item, r.value, "OK" if r.ok else "FAIL", r.why) for r in rows]
    widths = [max(len(x[i]) for x in (head, *body)) for i in range(3)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row[:3], widths, strict=True)) + ("  " + row[3] if row[3] else "")
             for row in (head, *body)]
    lines.insert(1, "  ".join("-" * w for w in widths) + "  ---")
    return "\n".join(line.rstrip() for line in lines)
