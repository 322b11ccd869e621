"""The shipped Foxglove layout: what tools/write_foxglove_layout.py writes, naming only topics and fields that exist."""

from __future__ import annotations

import json
import re
import runpy
from importlib.resources import files
from pathlib import Path

ROOT = Path(__file__).resolve().parents[4]
MSG = ROOT / "spinner_interfaces" / "msg"
TOPIC_TYPES = {"/sync/state": "SyncState", "/shaker/state": "ShakerState", "/spinners/state": "SpinnerStateArray",
               "/shadow/error": "ShadowError"}


def _fields(type_name: str) -> set[str]:
    text = (MSG / f"{type_name}.msg").read_text()
    return {line.split()[1] for line in text.splitlines() if line.strip() and not line.startswith("#")
            and "=" not in line.split("#")[0]}


def _strings(node) -> list[str]:
    if isinstance(node, dict):
        return [s for k, v in node.items() for s in ([k] if k.startswith("/") else []) + _strings(v)]
    if isinstance(node, list):
        return [s for v in node for s in _strings(v)]
    return [node] if isinstance(node, str) and node.startswith("/") else []


def test_shipped_layout_is_the_generators_output(tmp_path):
    shipped = Path(str(files("spinner_lab") / "data" / "foxglove_layout.json"))
    gen = runpy.run_path(str(ROOT / "tools" / "write_foxglove_layout.py"))
    out = tmp_path / "layout.json"
    out.write_text(json.dumps(json.loads(gen["layout"]().to_json()), indent=2) + "\n")
    assert out.read_text() == shipped.read_text()


def test_layout_names_only_offered_topics_and_existing_fields():
    doc = json.loads(Path(str(files("spinner_lab") / "data" / "foxglove_layout.json")).read_text())
    paths = _strings(doc)
    assert "/camera/view/compressed" in paths and "/camera/view/detections" in paths
    for path in paths:
        topic, _, rest = path.partition(".")
        if topic.startswith("/camera/view/"):
            continue
        assert topic in TOPIC_TYPES, path
        field = re.split(r"[.\[]", rest)[0]
        if topic == "/spinners/state":
            assert field == "spinners" and rest.split(".")[-1] in _fields("SpinnerState"), path
        else:
            assert field in _fields(TOPIC_TYPES[topic]), path
