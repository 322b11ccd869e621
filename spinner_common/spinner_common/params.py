"""A declared node parameter, ROS-free: name, default, description, range.

Nodes declare their ParamSpecs through :func:`spinner_common.node_utils.declare_parameters`;
the run checks a run description against the very same specs before any process starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter: name, default, description and optional numeric range [lo, hi]."""

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False

    def descriptor(self):
        """The rcl_interfaces ParameterDescriptor (with range) ROS tools show for this parameter."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        desc = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.lo is not None and self.hi is not None and not isinstance(self.default, bool):
            if isinstance(self.default, int):
                desc.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=0)]
            elif isinstance(self.default, float):
                desc.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi))]
        return desc

    def check(self, value: Any) -> str | None:
        """Why ``value`` is unacceptable, or None when it is fine (NaN and out-of-range refused)."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be finite, got {value}"
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if self.lo is not None and value < self.lo:
                return f"{self.name} = {value} is below its minimum {self.lo}"
            if self.hi is not None and value > self.hi:
                return f"{self.name} = {value} is above its maximum {self.hi}"
        return None
