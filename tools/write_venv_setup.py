"""Write ``local_setup.{sh,bash}`` into the venv so that it is a chainable ROS prefix.

colcon's ``ros2_ws/install/setup.bash`` sources the ``local_setup`` of every prefix
on AMENT_PREFIX_PATH / COLCON_PREFIX_PATH at build time. The venv holds the ROS 2
Jazzy wheels (an ament prefix); this script gives it the environment a sourced ROS
install would set. Rewritten only when its content changes.

It also sets what the wheels' start-up hook (``ros_wheels_bootstrapper.pth``) would: the hook
re-executes every Python started in the venv once, with LD_LIBRARY_PATH extended by the venv's
``lib`` and ``site-packages/ros_*.libs``, unless ``_ROS_WHEELS_BOOTSTRAP_COMPLETE`` is set. A sourced
shell sets both here, so a node, a test or ``spinner-lab`` starts once (measured: a bare interpreter
start 0.09 s with the re-exec, 0.04 s without).
"""

from __future__ import annotations

import sys
from pathlib import Path

TEMPLATE = """\
# ROS 2 Jazzy prefix of the project's virtual environment (written by tools/write_venv_setup.py).
_spinner_venv="{venv}"
_spinner_prepend() {{
  eval "_cur=\\"\\${{$1:-}}\\""
  case ":$_cur:" in *":$2:"*) ;; *) if [ -n "$_cur" ]; then export "$1=$2:$_cur"; else export "$1=$2"; fi;; esac
}}
export VIRTUAL_ENV="$_spinner_venv"
_spinner_prepend PATH "$_spinner_venv/bin"
_spinner_prepend AMENT_PREFIX_PATH "$_spinner_venv"
_spinner_prepend CMAKE_PREFIX_PATH "$_spinner_venv"
_spinner_prepend LD_LIBRARY_PATH "$_spinner_venv/lib"
{ros_libs}export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export ROS_DISTRO=jazzy
export ROS_VERSION=2
export ROS_PYTHON_VERSION=3
export RMW_IMPLEMENTATION="${{RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}}"
unset _cur _spinner_venv
unset -f _spinner_prepend
"""


def main(venv: Path) -> None:
    """Write the two setup files if their content differs."""
    site = venv / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    libs = sorted(str(d.resolve()) for d in site.glob("ros_*.libs") if d.is_dir())
    ros_libs = "".join(f'_spinner_prepend LD_LIBRARY_PATH "{d}"\n' for d in libs)
    text = TEMPLATE.format(venv=venv, ros_libs=ros_libs)
    for name in ("local_setup.sh", "local_setup.bash"):
        path = venv / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)


if __name__ == "__main__":
    main(Path(sys.argv[1]).resolve())
