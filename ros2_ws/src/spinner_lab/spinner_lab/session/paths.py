"""Where a session's parts are, from any path a user types for it.

A user may name a run's session directory (``run.yaml`` + ``bag/``, as ``spinner-lab run``
prints it), its bag directory (``metadata.yaml`` + ``<name>_<N>.mcap``) or one ``.mcap``
file; every session verb accepts each of them through :func:`resolve_bag`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .metadata import METADATA_FILENAME

RUN_DESCRIPTION_FILENAME = "run.yaml"
BAG_DIRNAME = "bag"
LOCK_FILENAME = "recording.lock"


@dataclass(frozen=True)
class BagPath:
    """A resolved session path.

    ``bag``: what to read, a bag directory or a lone ``.mcap`` file. ``bag_dir``: the bag
    directory that holds the storage files (for a ``.mcap`` file, its directory when that
    is a bag directory, else None). ``run_yaml``: the run description beside the bag, if any.
    """

    bag: Path
    bag_dir: Path | None
    run_yaml: Path | None


def _is_bag_dir(path: Path) -> bool:
    return path.is_dir() and (any(path.glob("*.mcap")) or (path / METADATA_FILENAME).exists()
                              or (path / LOCK_FILENAME).exists())


def _run_yaml_beside(bag_dir: Path) -> Path | None:
    run_yaml = bag_dir.parent / RUN_DESCRIPTION_FILENAME
    return run_yaml if run_yaml.is_file() else None


def resolve_bag(path: str | Path) -> BagPath:
    """Resolve a session directory, a bag directory or a ``.mcap`` file.

    Raises FileNotFoundError when ``path`` does not exist and ValueError (saying what was
    expected) when it exists but holds no recording.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such session directory, bag directory or .mcap file")
    if path.is_file():
        if path.suffix != ".mcap":
            raise ValueError(f"{path}: not a session (expected a session or bag directory, or a .mcap file)")
        parent = path.parent
        in_bag = ((parent / METADATA_FILENAME).exists() or (parent / LOCK_FILENAME).exists()
                  or path.stem.rsplit("_", 1)[0] == parent.name)
        return BagPath(bag=path, bag_dir=parent if in_bag else None,
                       run_yaml=_run_yaml_beside(parent) if in_bag else None)
    if _is_bag_dir(path):
        return BagPath(bag=path, bag_dir=path, run_yaml=_run_yaml_beside(path))
    if _is_bag_dir(path / BAG_DIRNAME):
        bag = path / BAG_DIRNAME
        return BagPath(bag=bag, bag_dir=bag, run_yaml=_run_yaml_beside(bag))
    inside = [d for d in sorted(path.iterdir()) if _is_bag_dir(d)]
    if len(inside) == 1:
        return BagPath(bag=inside[0], bag_dir=inside[0], run_yaml=_run_yaml_beside(inside[0]))
    found = f" (it holds {len(inside)} bag directories: name one)" if inside else ""
    raise ValueError(f"{path}: no recording here{found}; expected a session directory ({RUN_DESCRIPTION_FILENAME} "
                     f"+ {BAG_DIRNAME}/), a bag directory ({METADATA_FILENAME} + .mcap files) or a .mcap file")
