"""What a writer calls when its session is on disk: every registered session hook gets its path (ROS-free).

A package that keeps an index of sessions (the lab notebook, ``spinner_lab.catalogue``) names a
function ``f(path)`` in its ``setup.py`` under :data:`ENTRY_POINT_GROUP`::

    entry_points={"spinner_lab.session_written": ["catalogue = spinner_lab.catalogue:notify"]}

so that writers on any floor (``spinner-lab run``, ``plan``, ``commission``, ``calibrate-camera``,
``recover``) tell it without importing it. A hook that fails is a one-line notice on stderr,
never a failed session: the session is already written.
"""

from __future__ import annotations

import sys
from importlib.metadata import entry_points
from pathlib import Path

ENTRY_POINT_GROUP = "spinner_lab.session_written"


def session_written(path: str | Path) -> None:
    """Give ``path`` (a session directory or file just written or repaired) to every registered hook."""
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()(Path(path))
        except Exception as exc:  # an index can be rebuilt; the session must not fail for it
            print(f"spinner-lab: note: session hook '{ep.name}' failed on {path}: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
