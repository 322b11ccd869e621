"""Message definitions and type hashes from the installed interface files.

rosbag2's MCAP schema for a type is the root ``.msg`` text as installed, followed by
every dependency (lexicographic, depth first, each once) as a newline, 80 ``=``, a
newline, ``MSG: pkg/Type``, a newline and that type's ``.msg`` text. Files are looked
up in ``<prefix>/share/<pkg>/msg/`` for every prefix of ``AMENT_PREFIX_PATH`` and the
running interpreter's prefix (the venv).
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$")


def split_type_name(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type); ValueError otherwise."""
    match = _TYPE_NAME.match(type_name.strip())
    if not match:
        raise ValueError(f"message type: expected 'pkg/msg/Type', got {type_name!r}")
    return match.group(1), match.group(2)


def share_dirs() -> list[Path]:
    """The ``share`` directories searched, in order (AMENT_PREFIX_PATH, then sys.prefix)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share not in seen and share.is_dir():
            seen.append(share)
    return seen


def find_interface_file(type_name: str, suffix: str) -> Path:
    """The installed ``share/<pkg>/msg/<Type><suffix>`` file; FileNotFoundError naming the type."""
    pkg, name = split_type_name(type_name)
    for share in share_dirs():
        candidate = share / pkg / "msg" / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    searched = ", ".join(str(s) for s in share_dirs()) or "(none)"
    raise FileNotFoundError(f"no {name}{suffix} of package {pkg!r} found under {searched}")


def field_dependencies(msg_text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type`` (sorted, unique).

    Constants and comments are skipped; a type without a package is in ``package``.
    """
    deps: set[str] = set()
    for raw in msg_text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) < 2 or "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("=")):
            continue  # a constant (primitive) or malformed line
        base = re.sub(r"\[.*\]$", "", parts[0])
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVE_TYPES:
            continue
        if "/" in base:
            pkg, name = split_type_name(base)
        else:
            pkg, name = package, base
        deps.add(f"{pkg}/{name}")
    return sorted(deps)


@lru_cache(maxsize=256)
def _msg_text(type_name: str) -> str:
    return find_interface_file(type_name, ".msg").read_text(encoding="utf-8")


def message_definition(type_name: str) -> str:
    """The ros2msg schema text rosbag2 writes for ``type_name`` (``pkg/msg/Type``)."""
    root_pkg, root_name = split_type_name(type_name)
    text = _msg_text(f"{root_pkg}/{root_name}")
    seen: set[str] = set()
    parts = [text]

    def append_dependencies(msg_text: str, package: str) -> None:
        for dep in field_dependencies(msg_text, package):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _msg_text(dep)
            parts.append(f"\n{SEPARATOR}\nMSG: {dep}\n{dep_text}")
            append_dependencies(dep_text, dep.split("/")[0])

    append_dependencies(text, root_pkg)
    return "".join(parts)


@lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """``RIHS01_<hex>`` from the installed ``<Type>.json``, or '' when there is none."""
    pkg, name = split_type_name(type_name)
    try:
        path = find_interface_file(type_name, ".json")
    except FileNotFoundError:
        return ""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return ""
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == f"{pkg}/msg/{name}":
            return str(entry.get("hash_string", ""))
    return ""
