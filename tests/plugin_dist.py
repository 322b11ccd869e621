"""A plug-in installed from a test: one module and one entry point in a folder put on PYTHONPATH.

The folder holds ``<module>.py`` and a minimal ``<dist>-0.0.0.dist-info`` (METADATA,
entry_points.txt), which importlib.metadata finds like any installed distribution; no
file of the project is touched.
"""

from __future__ import annotations

from pathlib import Path


def install_plugin(folder: Path, module: str, source: str, group: str, entry: str) -> Path:
    """Write module ``module`` with ``source`` and register ``entry`` (``name = module:Object``) in ``group``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{module}.py").write_text(source)
    info = folder / f"{module}_plugin-0.0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}-plugin\nVersion: 0.0.0\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{entry}\n")
    return folder
