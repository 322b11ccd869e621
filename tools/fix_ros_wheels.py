"""Work around defect 1 of the ROS 2 Jazzy PyPI wheels (docs/ROS2_FROM_PYPI.md).

Exported CMake targets of several message packages name the include directories
of the machine that built the wheels (/opt/python/cp311-cp311/...). Rewrite them,
in every share/*/cmake/*.cmake file of the venv, to this venv's real Python and
numpy include directories. Idempotent; prints how many files it changed.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_MACHINE_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILD_MACHINE_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main(venv: Path) -> int:
    """Rewrite the foreign include paths under ``venv/share``; return the number of files changed."""
    replacements = {
        BUILD_MACHINE_NUMPY_INCLUDE: numpy.get_include(),
        BUILD_MACHINE_PYTHON_INCLUDE: sysconfig.get_paths()["include"],
    }
    changed = 0
    for path in sorted((venv / "share").glob("*/cmake/*.cmake")):
        text = path.read_text()
        new = text
        for old, real in replacements.items():
            new = new.replace(old, real)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"fix_ros_wheels: rewrote build-machine include paths in {changed} CMake files")
    return changed


if __name__ == "__main__":
    main(Path(sys.argv[1]).resolve())
