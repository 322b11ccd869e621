"""What a plan writes and shows, as bluesky document callbacks: results table, event stream, progress.

- ``results.csv``: one row per finished step (the primary stream's events), flushed at once;
  it is also what ``--resume`` reads to skip finished steps.
- ``events.jsonl``: every bluesky document (name, document), one JSON line each, appended.
- progress: a tqdm bar over the steps (step, its phase, the ETA) and a live table of results.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import threading
from pathlib import Path
from typing import Any

from bluesky.callbacks import LiveTable
from spinner_common.session_hooks import session_written

from spinner_lab.plans.devices import CALIBRATION_FIELDS, RESULT_FIELDS

READOUT = "step"
"""Name of the StepResultReadout device (its signals are ``step-<field>`` in the documents)."""

RESULT_COLUMNS = ("index", "label", "frequency_hz", "gamma_g", "displacement_mm", "initial_phase_rad", "settled",
                  "settle_s", *RESULT_FIELDS, "measure", *CALIBRATION_FIELDS, "d_mm", "d_over_lambda",
                  "delta_omega_rad_s")
"""Columns of results.csv (new ones are appended: a results table of an older plan keeps its own header)."""

TABLE_COLUMNS = ("label", "frequency_hz", "gamma_g", "mode", "mean_phase_rad", "std_phase_rad", "revolutions")


def finished_labels(results_csv: Path) -> set[str]:
    """Labels of the steps in a results table (none if it does not exist)."""
    if not results_csv.is_file():
        return set()
    with open(results_csv, newline="") as fh:
        return {row["label"] for row in csv.DictReader(fh)}


class ResultsTable:
    """Appends one CSV row per primary-stream event."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._primary: set[str] = set()

    def __call__(self, name: str, doc: dict[str, Any]) -> None:
        if name == "descriptor" and doc.get("name") == "primary":
            self._primary.add(doc["uid"])
        elif name == "event" and doc["descriptor"] in self._primary:
            row = {c: doc["data"].get(f"{READOUT}-{c}") for c in RESULT_COLUMNS}
            new = not self.path.is_file()
            columns = RESULT_COLUMNS
            if not new:  # resumed: the table's own header
                with open(self.path, newline="") as fh:
                    columns = tuple(next(csv.reader(fh), RESULT_COLUMNS))
            with open(self.path, "a", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
                if new:
                    writer.writeheader()
                writer.writerow(row)
            # the step's row in the lab notebook, beside the plan (indexing a plan directory takes seconds on a
            # loaded machine, which the next step must not wait for; the plan's end indexes it all again)
            threading.Thread(target=session_written, args=(self.path.parent,), name="notebook-row", daemon=True).start()


class EventStream:
    """Appends every document to a JSON-lines file."""

    def __init__(self, path: Path) -> None:
        self._fh = open(path, "a")

    def __call__(self, name: str, doc: dict[str, Any]) -> None:
        self._fh.write(json.dumps({"name": name, "doc": doc}, default=str) + "\n")
        self._fh.flush()

    def close(self) -> None:
        """Close the file."""
        self._fh.close()


def live_table() -> LiveTable:
    """bluesky's live table of the step results, on stderr (stdout ends with the plan directory)."""
    return LiveTable([f"{READOUT}-{c}" for c in TABLE_COLUMNS], default_prec=3,
                     out=lambda text: print(text, file=sys.stderr))


class Progress:
    """A tqdm bar over the plan's steps: the step, what it does, its phase; tqdm's ETA."""

    def __init__(self, total: int, done: int, name: str) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=done, unit="step", desc=f"plan {name}", file=sys.stderr,
                        mininterval=0.5)

    def __call__(self, what: str, info: dict[str, Any]) -> None:
        phase = info.get("phase_rad", info.get("mean_phase_rad", math.nan))
        extra = f" {100 * info['fraction']:.0f}%" if "fraction" in info else ""
        self.bar.set_postfix_str(f"{info['label']} {what}{extra} phase {phase:.3f} rad", refresh=False)
        if what == "done":
            self.bar.update(1)
        else:
            self.bar.refresh()

    def close(self) -> None:
        """Close the bar."""
        self.bar.close()
