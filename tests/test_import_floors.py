"""The floors are a checked contract: `lint-imports` passes on the tree and fails on a wrong-way import."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "spinner_common": ROOT / "spinner_common" / "spinner_common",
    "spinner_sim": ROOT / "spinner_sim" / "spinner_sim",
    "spinner_tracker": ROOT / "spinner_tracker" / "spinner_tracker",
    "shaker_bridge": ROOT / "shaker_bridge" / "shaker_bridge",
    "spinner_lab": ROOT / "ros2_ws" / "src" / "spinner_lab" / "spinner_lab",
}


def _copy_tree(dest: Path) -> None:
    for name, src in PACKAGES.items():
        shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", "data"))
    shutil.copy(ROOT / "pyproject.toml", dest / "pyproject.toml")


def _lint(where: Path) -> subprocess.CompletedProcess:
    lint = Path(sys.executable).with_name("lint-imports")
    assert lint.exists(), f"lint-imports is not installed beside {sys.executable} (import-linter, requirements.in)"
    env = {"PYTHONPATH": str(where), "PATH": "/usr/bin:/bin"}
    return subprocess.run([str(lint), "--no-cache", "--config", str(where / "pyproject.toml")], cwd=where,
                          env=env, capture_output=True, text=True, timeout=120)


def test_floors_hold_on_the_tree(tmp_path):
    _copy_tree(tmp_path)
    result = _lint(tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "broken" in result.stdout and " 0 broken" in result.stdout


def test_core_importing_the_top_floor_breaks_the_floors(tmp_path):
    _copy_tree(tmp_path)
    core = tmp_path / "spinner_sim" / "dynamics.py"
    core.write_text(core.read_text() + "\nimport spinner_lab.run_config  # noqa: E402,F401\n")
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert "Floors" in result.stdout and "BROKEN" in result.stdout
    assert "spinner_sim.dynamics -> spinner_lab.run_config" in result.stdout


def test_core_importing_rclpy_breaks_ros_free_cores(tmp_path):
    _copy_tree(tmp_path)
    core = tmp_path / "shaker_bridge" / "controller.py"
    core.write_text(core.read_text() + "\nimport rclpy  # noqa: E402,F401\n")
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert "Cores are ROS-free" in result.stdout and "BROKEN" in result.stdout


def test_analysis_maths_importing_the_plots_breaks_its_contract(tmp_path):
    _copy_tree(tmp_path)
    maths = tmp_path / "spinner_lab" / "analysis" / "pair.py"
    maths.write_text(maths.read_text() + "\nimport spinner_lab.analysis.plots  # noqa: E402,F401\n")
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert "Analysis: the maths" in result.stdout and "BROKEN" in result.stdout
