"""What the plan tests read back: the plan-event marks a plan's recording holds (``/plan/events``, JSON, read
with the mcap reader) and its results table."""

import csv
import json
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def read_marks(bag_dir: Path) -> list[dict]:
    """Every mark of every ``.mcap`` file of ``bag_dir``, in file order."""
    out = []
    for mcap_file in sorted(bag_dir.glob("*.mcap")):
        with open(mcap_file, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            out += [json.loads(m.data) for *_, m in reader.iter_decoded_messages(topics=["/plan/events"])]
    return out


def read_results(path: Path) -> list[dict]:
    """The rows of a plan's ``results.csv`` (none while it does not exist yet)."""
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
