"""Helpers for integration tests that start real ROS 2 processes.

Processes inherit the test session's DDS isolation (see the root conftest.py).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PROCS = Path(__file__).parent / "procs"


def start_python(script: str | Path, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """Start ``python script args...`` with captured text output and the session environment (+ ``env``)."""
    full_env = {**os.environ, **(env or {})}
    return subprocess.Popen(
        [sys.executable, str(script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=full_env,
    )


def start_node(package: str, executable: str, *ros_args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """Start an installed node as ``ros2 run`` would, with ``--ros-args`` followed by ``ros_args``."""
    from spinner_lab.run_nodes import find_executable

    argv = [str(find_executable(package, executable)), "--ros-args", *ros_args]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, **(env or {})})


def stop(proc: subprocess.Popen, timeout_s: float = 10.0) -> tuple[str, str]:
    """Interrupt a process (SIGINT, then kill), returning its (stdout, stderr)."""
    if proc.poll() is None:
        proc.send_signal(subprocess.signal.SIGINT)
    try:
        return proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()
