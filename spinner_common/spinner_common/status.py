"""Named status codes of the topic contract, ROS-free (the values of the .msg constants).

`SpinnerState.status` and `ShakerState.state` carry these numbers; the ROS-free cores and
the analysis read recordings with them without importing the generated messages.
``spinner_common/test/test_status.py`` checks them against spinner_interfaces.
"""

from __future__ import annotations

from enum import IntEnum


class SpinnerStatus(IntEnum):
    """`SpinnerState.status`: how good one spinner's measurement in one frame is."""

    OK = 0
    DEGRADED = 1
    COASTING = 2
    LOST = 3
    REACQUIRED = 4


class ShakerControlState(IntEnum):
    """`ShakerState.state`: the shaker controller's state."""

    IDLE = 0
    RAMPING = 1
    HOLDING = 2
    STOPPING = 3
    FAULT = 4
