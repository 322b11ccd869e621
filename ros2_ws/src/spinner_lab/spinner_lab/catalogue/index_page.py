"""The catalogue's index page: one HTML file, a table of the sessions and plan steps with a thumbnail of the
phase difference phi(t) each and links to their reports (ROS-free; matplotlib, Agg).

Thumbnails are small PNGs embedded in the page (``data:`` URIs), so the page is one file; the links
(each run's ``analysis/report.html``, a commissioning's or calibration's picture) are relative to the
page, so it works offline and moves with the root when written inside it. phi(t) comes from a run's
``analysis/phase.csv`` and, for a plan attempt or step, from the attempt's recording (a step: its hold,
``t_start_s`` .. ``t_end_s`` of its results row).
"""

from __future__ import annotations

import base64
import csv
import io
import json
import math
import os
from html import escape
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from spinner_common.phase import ANTI_PHASE_RAD

from .scan import ANALYSIS_DIR

PHASE_CSV = "phase.csv"  # spinner_lab.analysis.outputs writes it
THUMB_SIZE_IN = (2.2, 0.8)
THUMB_DPI = 64
"""A thumbnail is about 140 x 50 px (2 to 6 kB as PNG)."""

_STYLE = """body{font-family:sans-serif;margin:1.5em;color:#222}table{border-collapse:collapse}
th,td{border:1px solid #bbb;padding:.2em .5em;font-size:90%}th{background:#eee}td.num{text-align:right}
img.thumb{display:block;width:140px;height:auto}img.picture{display:block;width:140px}"""


def _run_phi(session: Path) -> tuple[np.ndarray, np.ndarray] | None:
    try:
        with open(session / ANALYSIS_DIR / PHASE_CSV, newline="", encoding="utf-8") as fh:
            rows = [(float(r["t_s"]), float(r["phi_rad"])) for r in csv.DictReader(fh)]
    except (OSError, KeyError, ValueError):
        return None
    return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows])) if rows else None


class _Recordings:
    """phi(t) of plan attempts, read from their recordings once each."""

    def __init__(self) -> None:
        self._cache: dict[Path, tuple[np.ndarray, np.ndarray] | None] = {}

    def phi(self, attempt: Path) -> tuple[np.ndarray, np.ndarray] | None:
        """(stamps s, theta_2 - theta_1 rad) of the attempt's ``spinners/state`` (the first two ids)."""
        if attempt not in self._cache:
            from spinner_lab.analysis.session import read_session_states

            try:
                states = read_session_states(attempt)[0]
            except (ValueError, OSError):
                states = []
            ids = sorted({i for s in states for i in s.spinners})[:2]
            pairs = [(s.stamp_ns * 1e-9, s.spinners[ids[1]][0] - s.spinners[ids[0]][0]) for s in states
                     if len(ids) == 2 and all(i in s.spinners for i in ids)]
            self._cache[attempt] = (np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])) \
                if len(pairs) >= 2 else None
        return self._cache[attempt]


def _window(series: tuple[np.ndarray, np.ndarray] | None, row: dict[str, Any]):
    """A step's hold out of its attempt's phi(t)."""
    if series is None:
        return None
    try:
        result = json.loads(row.get("result_json") or "{}")
        t0, t1 = float(result["t_start_s"]), float(result["t_end_s"])
    except (KeyError, TypeError, ValueError):
        return None
    t, phi = series
    keep = (t >= t0) & (t <= t1)
    return (t[keep], phi[keep]) if keep.sum() >= 2 else None


def thumbnail_png(t_s: np.ndarray, phi_rad: np.ndarray) -> bytes:
    """phi(t) as a small PNG: the curve, and the in-phase (0) and anti-phase (pi/3) levels it is folded on."""
    fig, ax = plt.subplots(figsize=THUMB_SIZE_IN, dpi=THUMB_DPI)
    try:
        ax.plot(t_s - t_s[0], phi_rad, lw=1.0, color="tab:blue")
        lo, hi = float(np.nanmin(phi_rad)), float(np.nanmax(phi_rad))
        for level in (0.0, ANTI_PHASE_RAD):
            if lo - 0.5 <= level <= hi + 0.5:
                ax.axhline(level, color="0.6", lw=0.6, ls="--")
        ax.set_xticks([])
        ax.tick_params(labelsize=5, length=2, pad=1)
        ax.margins(x=0)
        fig.subplots_adjust(left=0.16, right=0.99, top=0.97, bottom=0.05)
        out = io.BytesIO()
        fig.savefig(out, format="png", dpi=THUMB_DPI)
        return out.getvalue()
    finally:
        plt.close(fig)


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "<td></td>"
    if isinstance(value, float):
        return f'<td class="num">{value:.4g}</td>'
    if isinstance(value, int):
        return f'<td class="num">{value}</td>'
    return f"<td>{escape(str(value))}</td>"


def write_index_page(root: Path, rows: list[dict[str, Any]], columns: list[str], out: Path) -> Path:
    """Write the page for ``rows`` (catalogue rows holding at least path, kind, report, attempt and
    result_json) showing ``columns``; returns its path."""
    root, out = Path(root), Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    recordings = _Recordings()
    here = out.parent.resolve()
    body = []
    for row in rows:
        kind = row["kind"]
        series = None
        if kind == "run":
            series = _run_phi(root / row["path"])
        elif kind == "plan attempt":
            series = recordings.phi(root / row["path"])
        elif kind == "plan step" and row.get("attempt"):
            series = _window(recordings.phi(root / row["attempt"]), row)
        report = row.get("report")
        href = Path(os.path.relpath((root / report).resolve(), here)).as_posix() if report else None
        if series is not None and len(series[0]) >= 2:
            data = base64.b64encode(thumbnail_png(*series)).decode("ascii")
            thumb = f'<img class="thumb" alt="phi(t)" src="data:image/png;base64,{data}">'
        elif href and href.endswith(".png"):
            thumb = f'<img class="picture" alt="picture" src="{escape(href)}">'
        else:
            thumb = ""
        link = f'<a class="report" href="{escape(href)}">{"report" if href.endswith(".html") else "picture"}</a>' \
            if href else ""
        cells = "".join(_cell(row.get(c)) for c in columns)
        body.append(f"<tr><td>{thumb}</td>{cells}<td>{link}</td></tr>")
    head = "".join(f"<th>{escape(c)}</th>" for c in ["phi(t)", *columns, "report"])
    page = (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Sessions in {escape(str(root))}</title>"
            f"<style>{_STYLE}</style></head><body><h1>Sessions in {escape(str(root))}</h1>"
            f"<p>{len(rows)} entries, newest first (phi(t): the phase difference, rad; dashed: 0 and pi/3).</p>"
            f"<table class=\"sessions\"><tr>{head}</tr>\n" + "\n".join(body) + "\n</table></body></html>\n")
    out.write_text(page, encoding="utf-8")
    return out
