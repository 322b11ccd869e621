"""Parameters that more than one node package declares, each with its one range (ROS-free).

The drive is set on the shaker (the set point it ramps to) and on the simulator (its own
drive until a ``shaker/state`` arrives); the camera scale is the renderer's and the
tracker's. Each node declares the spec from here (``dataclasses.replace`` may reword the
description, never the range), so a run description is checked against one range.
"""

from __future__ import annotations

from spinner_common.params import ParamSpec

FREQUENCY_HZ = ParamSpec("frequency_hz", 90.0, "drive frequency, Hz", 10.0, 500.0)
"""The rig's drive band (shaker, amplifier and the shipped Faraday table)."""

GAMMA_G = ParamSpec("gamma_g", 1.6, "peak bath acceleration set point, g", 0.0, 5.0)
"""Up to 5 g; the shaker's safety ceiling (user ceiling, Faraday margin) may be lower at a frequency."""

PX_PER_MM = ParamSpec("px_per_mm", 12.0, "camera scale, px/mm", 1.0, 1000.0)
