"""The project's angle tables as pair series, ROS-free.

- wide: a ``spinner-lab simulate`` trajectory (``t_s, theta_1_rad.., omega_1_rad_s..``),
  one row per instant (:func:`load_trajectory_csv`);
- long: one row per spinner per frame with at least ``t_s, spinner, theta_rad``, and
  ``omega_rad_s``, ``status`` (a SpinnerStatus name or number) and ``design`` when
  present: the ``spinner-lab track`` CSV (``frame, t_s, spinner, x_px, y_px,
  theta_rad, omega_rad_s, quality, status``) and the renderer's ``ground_truth.csv``
  (:func:`load_long_table`; rows go through the same checks as a session's states).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from spinner_common.status import SpinnerStatus

from .pair import PairSeries
from .states import StateSample, pair_from_states

LONG_TABLE_COLUMNS = ("t_s", "spinner", "theta_rad")


def read_header(path: Path) -> list[str]:
    """The column names of a CSV's first line; ValueError when unreadable or empty."""
    try:
        with open(path, encoding="utf-8") as stream:
            header = [h.strip() for h in stream.readline().strip().split(",")]
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: unreadable CSV: {exc}") from None
    if header == [""]:
        raise ValueError(f"{path}: the file is empty")
    return header


def is_long_table(header: list[str]) -> bool:
    """True for a long table (one row per spinner per frame)."""
    return all(c in header for c in LONG_TABLE_COLUMNS)


def load_trajectory_csv(path: str | Path, pair: tuple[int, int] = (1, 2)) -> PairSeries:
    """A ``spinner-lab simulate`` CSV (t_s, theta_k_rad..., omega_k_rad_s...) as a pair series."""
    path = Path(path)
    header = read_header(path)
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable trajectory CSV: {exc}") from None
    need = ["t_s"] + [f"theta_{k}_rad" for k in pair]
    missing = [c for c in need if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} (header: {','.join(header)})")
    if table.shape[0] == 0 or table.shape[1] != len(header):
        raise ValueError(f"{path}: {table.shape[0]} data rows of {table.shape[1]} values for {len(header)} columns")
    col = {name: table[:, k] for k, name in enumerate(header)}
    theta = np.column_stack([col[f"theta_{k}_rad"] for k in pair])
    omega_names = [f"omega_{k}_rad_s" for k in pair]
    omega = np.column_stack([col[n] for n in omega_names]) if all(n in col for n in omega_names) else None
    if omega is None:
        omega = np.gradient(theta, col["t_s"], axis=0)
    return PairSeries(path.stem, col["t_s"], theta[:, 1] - theta[:, 0], theta_rad=theta, omega_rad_s=omega,
                      spinner_ids=pair)


def trajectory_states(path: str | Path) -> list[StateSample]:
    """Every spinner of a ``spinner-lab simulate`` CSV as one sample per row (ids 1..N, status OK)."""
    path = Path(path)
    header = read_header(path)
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable trajectory CSV: {exc}") from None
    col = {name: table[:, k] for k, name in enumerate(header)}
    ids = [k for k in range(1, len(header)) if f"theta_{k}_rad" in col]
    omega = {k: col.get(f"omega_{k}_rad_s", np.zeros(table.shape[0])) for k in ids}
    return [StateSample(round(float(t) * 1e9),
                        {k: (float(col[f"theta_{k}_rad"][r]), float(omega[k][r]), SpinnerStatus.OK, False)
                         for k in ids}, dict.fromkeys(ids, ""))
            for r, t in enumerate(col["t_s"])]


def _status(text: str) -> int:
    text = text.strip()
    if not text:
        return SpinnerStatus.OK
    if text.lstrip("-").isdigit():
        return int(text)
    try:
        return SpinnerStatus[text]
    except KeyError:
        raise ValueError(f"status {text!r} is not one of {', '.join(s.name for s in SpinnerStatus)}") from None


def read_long_table(path: str | Path) -> list[StateSample]:
    """The rows of a long table grouped into one sample per time stamp (t_s), in file order."""
    path = Path(path)
    header = read_header(path)
    if not is_long_table(header):
        raise ValueError(f"{path}: a long table needs the columns {', '.join(LONG_TABLE_COLUMNS)} "
                         f"(header: {','.join(header)})")
    by_stamp: dict[int, StateSample] = {}
    with open(path, encoding="utf-8", newline="") as stream:
        for line_no, row in enumerate(csv.DictReader(stream), start=2):
            try:
                t_s = float(row["t_s"])
                if not math.isfinite(t_s):
                    raise ValueError(f"t_s {row['t_s']!r} is not finite")
                spinner = int(row["spinner"])
                state = (float(row["theta_rad"]), float(row.get("omega_rad_s") or 0.0),
                         _status(row.get("status") or ""), False)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{path}: row {line_no}: {exc}") from None
            sample = by_stamp.setdefault(round(t_s * 1e9), StateSample(round(t_s * 1e9), {}, {}))
            sample.spinners[spinner] = state
            sample.designs[spinner] = row.get("design") or ""
    if not by_stamp:
        raise ValueError(f"{path}: no data rows")
    return list(by_stamp.values())


def load_long_table(path: str | Path, pair: tuple[int, int] | None = None) -> PairSeries:
    """A long table as a pair series (ids ``pair``, default the two seen most); notes in its warnings."""
    path = Path(path)
    warnings: list[str] = []
    series, _, _ = pair_from_states(read_long_table(path), None, path.stem, warnings, pair)
    series.warnings.extend(warnings)
    return series
