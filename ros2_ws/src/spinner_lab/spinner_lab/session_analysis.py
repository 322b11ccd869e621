"""Analysis of a recorded session, a simulated trajectory or the authors' data, ROS-free.

:func:`analyze_session` is what ``spinner-lab run`` and ``spinner-lab analyze`` call:
it reads a pair of angle series, computes phi = theta_2 - theta_1, its one-revolution
trailing mean, the mean phase modulo the three-fold symmetry and the classification
(:mod:`spinner_lab.pair_analysis`), and writes ``phase.csv``, PNG plots and
``summary.yaml``. Inputs:

- a session directory of ``spinner-lab run`` (``run.yaml``, ``bag/``), a bag
  directory or a bare ``.mcap``: topic ``spinners/state`` (SpinnerStateArray, decoded
  with the ros2msg schema stored in the file) and, when present, ``sim/ground_truth``
  (tracker-vs-truth angle error at identical header stamps);
- a ``spinner-lab simulate`` CSV (``t_s, theta_1_rad.., omega_1_rad_s..``);
- an authors' CSV (first row ``0..N-1``) or their DataCollection directory.

Damaged sessions give what is readable, with warnings (logged and in summary.yaml);
unusable input raises ValueError with a message naming the file and the problem.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from spinner_common.phase import SYMMETRY_PERIOD_RAD

from .authors_data import analyze_authors_csv, analyze_authors_data, is_authors_csv
from .pair_analysis import (
    AnalysisResult,
    PairSeries,
    TrackingError,
    analyze_pair,
    tracking_error,
    write_outputs,
)

STATE_TOPIC = "spinners/state"
TRUTH_TOPIC = "sim/ground_truth"
STATE_TYPE = "spinner_interfaces/msg/SpinnerStateArray"
STATUS_COASTING = 2
STATUS_LOST = 3


@dataclass(frozen=True)
class StateSample:
    """One decoded SpinnerStateArray: stamp (ns) and per-id (theta_rad, omega_rad_s, status, unwrap_reset)."""

    stamp_ns: int
    spinners: dict[int, tuple[float, float, int, bool]]
    designs: dict[int, str]


# ----------------------------------------------------------------------------- sessions
def resolve_bag(path: Path) -> tuple[Path, Path | None]:
    """The bag (directory or .mcap) of a session path, and its run.yaml if there is one."""
    if path.is_file():
        if path.suffix != ".mcap":
            raise ValueError(f"{path}: not a session (expected a session or bag directory, or a .mcap file)")
        return path, None
    if (path / "bag").is_dir():
        run_yaml = path / "run.yaml"
        return path / "bag", run_yaml if run_yaml.is_file() else None
    if any(path.glob("*.mcap")) or (path / "metadata.yaml").exists():
        run_yaml = path.parent / "run.yaml"
        return path, run_yaml if run_yaml.is_file() else None
    raise ValueError(f"{path}: no recording here (expected run.yaml + bag/, a bag directory with metadata.yaml "
                     f"and .mcap files, or a .mcap file)")


def _free_speed(run_yaml: Path | None, warnings: list[str]) -> float | None:
    """Mean |free speed| of the spinners in run.yaml (None if absent or unreadable)."""
    if run_yaml is None:
        return None
    try:
        doc = yaml.safe_load(run_yaml.read_text(encoding="utf-8")) or {}
        speeds = [abs(float(s["free_speed_rad_s"])) for s in doc.get("spinners", []) if "free_speed_rad_s" in s]
    except (OSError, yaml.YAMLError, TypeError, ValueError, KeyError, AttributeError) as exc:
        warnings.append(f"{run_yaml}: unreadable ({exc}); free speeds unknown")
        return None
    return float(np.mean(speeds)) if speeds else None


def _typestore(schema_text: str):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(schema_text, STATE_TYPE))
    return store


def _find_topic(topics: dict, suffix: str) -> str | None:
    names = [n for n, t in topics.items() if n.rstrip("/").endswith(suffix) and t.type == STATE_TYPE]
    return min(names, key=len) if names else None


def _decode(store, records: Iterable, warnings: list[str], topic: str) -> list[StateSample]:
    out: list[StateSample] = []
    bad = 0
    for rec in records:
        try:
            msg = store.deserialize_cdr(rec.data, STATE_TYPE)
        except Exception:  # rosbags raises several types on malformed CDR
            bad += 1
            continue
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        out.append(StateSample(
            stamp,
            {int(s.id): (float(s.theta_rad), float(s.omega_rad_s), int(s.status), bool(s.unwrap_reset))
             for s in msg.spinners},
            {int(s.id): str(s.design) for s in msg.spinners},
        ))
    if bad:
        warnings.append(f"{topic}: {bad} message(s) could not be decoded and were skipped")
    return out


def read_session_states(path: str | Path) -> tuple[list[StateSample], list[StateSample], Path | None, list[str]]:
    """Decoded ``spinners/state`` and ``sim/ground_truth`` samples, run.yaml path, warnings."""
    from .session import SessionReader

    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such session directory or file")
    bag, run_yaml = resolve_bag(path)
    warnings: list[str] = []
    try:
        reader = SessionReader(bag, on_warning=warnings.append)
        topics = reader.topics()
        schemas = reader.schemas()
    except (FileNotFoundError, OSError, ValueError) as exc:
        raise ValueError(f"{bag}: unreadable session: {exc}") from None
    state_topic = _find_topic(topics, STATE_TOPIC)
    if state_topic is None:
        found = ", ".join(f"{n} ({t.type})" for n, t in sorted(topics.items())) or "no topics"
        raise ValueError(f"{bag}: no {STATE_TOPIC} topic of type {STATE_TYPE} (found: {found})")
    schema = schemas.get(STATE_TYPE, "")
    if not schema.strip():
        raise ValueError(f"{bag}: the file holds no message definition for {STATE_TYPE}")
    try:
        store = _typestore(schema)
    except Exception as exc:  # a schema rosbags cannot parse
        raise ValueError(f"{bag}: the stored definition of {STATE_TYPE} does not parse: {exc}") from None
    truth_topic = _find_topic(topics, TRUTH_TOPIC)
    wanted = {state_topic} | ({truth_topic} if truth_topic else set())
    by_topic: dict[str, list] = {name: [] for name in wanted}
    try:
        for rec in reader.messages(topics=wanted):
            by_topic[rec.topic].append(rec)
    except (OSError, ValueError, EOFError) as exc:
        warnings.append(f"{bag}: reading stopped early: {exc}")
    states = _decode(store, by_topic[state_topic], warnings, state_topic)
    truth = _decode(store, by_topic[truth_topic], warnings, truth_topic) if truth_topic else []
    return states, truth, run_yaml, warnings


def _pair_ids(samples: list[StateSample], pair: tuple[int, int] | None) -> tuple[int, int]:
    """The requested ids (checked), else the two ids present in the most messages (ascending)."""
    counts: dict[int, int] = {}
    for s in samples:
        for i in s.spinners:
            counts[i] = counts.get(i, 0) + 1
    if pair is not None:
        missing = [i for i in pair if i not in counts]
        if missing:
            raise ValueError(f"pair: spinner id(s) {missing} not in the states (ids found: {sorted(counts)})")
        return pair
    if len(counts) < 2:
        raise ValueError(f"the states hold {len(counts)} spinner id(s); a pair needs two")
    best = sorted(counts, key=lambda i: (-counts[i], i))[:2]
    return (min(best), max(best))


def _by_stamp(samples: list[StateSample], ids: tuple[int, int]) -> dict[int, StateSample]:
    """Samples holding both ids, keyed (and de-duplicated) by stamp."""
    return {s.stamp_ns: s for s in samples if ids[0] in s.spinners and ids[1] in s.spinners}


def _stitch_resets(theta: np.ndarray, omega: np.ndarray, t_s: np.ndarray, reset: np.ndarray) -> int:
    """Continue each spinner's angle across unwrap resets (in place); returns how many were stitched.

    A reset restarts theta on an unknown branch; the three-fold symmetry leaves it
    known modulo 2 pi/3, so the new branch is shifted by the multiple of 2 pi/3 that
    lands nearest the prediction theta[k-1] + omega[k-1] dt.
    """
    n = 0
    for k, j in zip(*np.nonzero(reset), strict=True):
        if k == 0:
            continue
        predicted = theta[k - 1, j] + omega[k - 1, j] * (t_s[k] - t_s[k - 1])
        shift = SYMMETRY_PERIOD_RAD * np.round((predicted - theta[k, j]) / SYMMETRY_PERIOD_RAD)
        theta[k:, j] += shift
        n += 1
    return n


def session_pair(states: list[StateSample], free_speed: float | None, label: str, warnings: list[str],
                 pair: tuple[int, int] | None = None) -> tuple[PairSeries, np.ndarray, tuple[int, int]]:
    """The pair series of decoded states (LOST samples dropped), its stamps (ns) and ids.

    ``pair``: the spinner ids (phi = theta_pair[1] - theta_pair[0]); default the two
    ids present most often, in ascending order.
    """
    if not states:
        raise ValueError(f"{label}: no readable {STATE_TOPIC} messages")
    ids = _pair_ids(states, pair)
    if pair is None and len({i for s in states for i in s.spinners}) > 2:
        warnings.append(f"{label}: more than two spinners; analysing ids {ids[0]} and {ids[1]}")
    rows = _by_stamp(states, ids)
    if len(rows) < 4:
        raise ValueError(f"{label}: {len(rows)} message(s) hold both spinners {ids}; a record needs at least 4")
    stamps = np.array(sorted(rows), dtype=np.int64)
    data = np.array([[rows[s].spinners[i][:3] for i in ids] for s in stamps], dtype=float)  # (T, 2, 3)
    reset = np.array([[rows[s].spinners[i][3] for i in ids] for s in stamps], dtype=bool).reshape(-1, 2)
    status = data[:, :, 2].astype(int)
    keep = np.all(status != STATUS_LOST, axis=1)
    if not np.all(keep):
        warnings.append(f"{label}: {int(np.sum(~keep))} sample(s) with a LOST spinner dropped")
    if np.any(status[keep] == STATUS_COASTING):
        warnings.append(f"{label}: {int(np.sum(np.any(status[keep] == STATUS_COASTING, axis=1)))} sample(s) "
                        f"with a COASTING spinner (predicted angles) kept")
    finite = np.all(np.isfinite(data[:, :, :2]), axis=(1, 2))
    if not np.all(finite[keep]):
        warnings.append(f"{label}: {int(np.sum(keep & ~finite))} sample(s) with non-finite theta/omega dropped")
    keep &= finite
    stamps, data, reset = stamps[keep], data[keep], reset[keep]
    if stamps.size < 4:
        raise ValueError(f"{label}: {stamps.size} usable sample(s) of spinners {ids}; a record needs at least 4")
    t_s = (stamps - stamps[0]) / 1e9
    theta = data[:, :, 0].copy()
    omega = data[:, :, 1].copy()
    if not np.any(omega):
        omega = np.gradient(theta, t_s, axis=0)
        warnings.append(f"{label}: omega_rad_s is zero throughout; speeds from the angles instead")
    if np.all(theta[0] == 0.0):
        warnings.append(f"{label}: both angles are 0 at the first frame (tracker theta_reference first_frame?): "
                        f"phi is then relative to the unknown initial phase difference")
    stitched = _stitch_resets(theta, omega, t_s, reset)
    if stitched:
        warnings.append(f"{label}: {stitched} unwrap reset(s) stitched modulo 2 pi/3")
    dt = np.diff(t_s)
    gaps = int(np.sum(dt > 1.5 * np.median(dt)))
    if gaps:
        warnings.append(f"{label}: {gaps} gap(s) longer than 1.5 frame intervals (dropped frames)")
    first = rows[int(stamps[0])]
    designs = (first.designs.get(ids[0], ""), first.designs.get(ids[1], ""))
    series = PairSeries(label, t_s, theta[:, 1] - theta[:, 0], theta_rad=theta, omega_rad_s=omega,
                        free_speed_rad_s=free_speed, spinner_ids=ids, designs=designs)
    return series, stamps, ids


def _truth_error(tracked: PairSeries, stamps: np.ndarray, truth: list[StateSample], ids: tuple[int, int],
                 warnings: list[str]) -> TrackingError | None:
    rows = _by_stamp(truth, ids)
    idx = [k for k, s in enumerate(stamps) if int(s) in rows]
    if not idx:
        warnings.append(f"{TRUTH_TOPIC}: no stamps identical to {STATE_TOPIC}; no tracking error computed")
        return None
    true = np.array([[rows[int(stamps[k])].spinners[i][0] for i in ids] for k in idx])
    return tracking_error(tracked.t_s[idx], tracked.theta_rad[idx], true)


def analyze_recording(path: Path, out_dir: Path, plots: bool = True,
                      pair: tuple[int, int] | None = None) -> AnalysisResult:
    """Analyse a session (directory, bag directory or .mcap) into ``out_dir``."""
    states, truth, run_yaml, warnings = read_session_states(path)
    free = _free_speed(run_yaml, warnings)
    tracked, stamps, ids = session_pair(states, free, STATE_TOPIC, warnings, pair)
    truth_result = tracking = None
    if truth:
        try:
            truth_series, _, _ = session_pair(truth, free, TRUTH_TOPIC, warnings, ids)
            truth_result = analyze_pair(truth_series)
        except ValueError as exc:
            warnings.append(f"{TRUTH_TOPIC}: not analysed: {exc}")
        tracking = _truth_error(tracked, stamps, truth, ids, warnings)
    return write_outputs(out_dir, str(path), "session", [tracked], [analyze_pair(tracked)],
                         truth=truth_result, tracking=tracking, warnings=warnings, plots=plots)


# ----------------------------------------------------------------------------- trajectory CSV
def load_trajectory_csv(path: str | Path, pair: tuple[int, int] = (1, 2)) -> PairSeries:
    """A ``spinner-lab simulate`` CSV (t_s, theta_k_rad..., omega_k_rad_s...) as a pair series."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as stream:
            header = stream.readline().strip().split(",")
        if not header or header == [""]:
            raise ValueError("the file is empty")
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


# ----------------------------------------------------------------------------- entry point
def analyze_session(path: str | Path, out_dir: str | Path, *, plots: bool = True,
                    pair: tuple[int, int] | None = None) -> AnalysisResult:
    """Analyse a recording, a trajectory CSV or the authors' data; write results into ``out_dir``.

    Writes ``phase.csv``, ``phase_difference.png`` (Fig. 2 style), ``speeds_and_phase.png``
    (Fig. 6 style, when per-spinner speeds exist), ``tracking_error.{csv,png}`` (with
    ground truth) and ``summary.yaml``; ``plots=False`` skips the PNGs; ``pair`` picks
    two spinner ids of a session or trajectory (default: spinners 1 and 2, or for a
    session the two ids seen most often). For the authors' DataCollection directory the
    result of its first data set is returned; see
    :func:`spinner_lab.authors_data.analyze_authors_data` for all of them.
    Raises ValueError on unusable input; warnings are logged (logger ``spinner_lab.pair_analysis``)
    and kept in the result and summary.yaml.
    """
    path, out_dir = Path(path), Path(out_dir)
    if not path.exists():
        raise ValueError(f"{path}: no such file or directory")
    if path.is_file() and path.suffix.lower() == ".csv":
        if is_authors_csv(path):
            result = analyze_authors_csv(path, out_dir, plots=plots)
        else:
            try:
                series = load_trajectory_csv(path, pair or (1, 2))
            except ValueError as exc:
                raise ValueError(f"{exc}; expected a spinner-lab simulate CSV or an authors' data CSV") from None
            result = write_outputs(out_dir, str(path), "trajectory-csv", [series], [analyze_pair(series)],
                                   plots=plots)
    elif path.is_dir() and not (path / "bag").is_dir() and (path / "Bistability").is_dir():
        result = next(iter(analyze_authors_data(path, out_dir, plots=plots).values()))
    else:
        result = analyze_recording(path, out_dir, plots=plots, pair=pair)
    return result


def format_result(result: AnalysisResult) -> list[str]:
    """Human-readable lines: one per record, then the split when there are several."""
    lines = []
    for p in result.pairs:
        phase = "n/a" if not math.isfinite(p.mean_phase_rad) else f"{p.mean_phase_rad:.4f} rad"
        lines.append(f"{p.label}: {p.mode}, mean phase {phase}, drift {p.drift_rate_rad_s:+.4f} rad/s, "
                     f"window {p.window_samples} samples, {p.n_samples} samples")
    if result.bistable is not None:
        b = result.bistable
        lines.append(f"groups: {b.low_mean_rad:.4f} rad ({len(b.low_members)}) and {b.high_mean_rad:.4f} rad "
                     f"({len(b.high_members)}): {'bistable' if b.bistable else 'not bistable'}")
    if result.tracking is not None:
        t = result.tracking
        lines.append(f"tracker vs truth: rms {t.rms_rad[0]:.3g}, {t.rms_rad[1]:.3g} rad; "
                     f"max {t.max_abs_rad[0]:.3g}, {t.max_abs_rad[1]:.3g} rad; slips {t.branch_slips}")
    return lines
