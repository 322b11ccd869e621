"""spinner_tracker: each spinner's unwrapped angle and speed from camera frames (ROS-free core).

Entry point: :class:`spinner_tracker.tracker.Tracker`; frame sources in
:mod:`spinner_tracker.sources`; the ``track`` verb in :mod:`spinner_tracker.cli`.
"""

__version__ = "0.1.0"
