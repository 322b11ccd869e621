"""Reading the authors' experimental data (harrislab-brown/SyncSpinners, DataCollection), ROS-free.

Format (see ``data/syncspinners/README.md``): CSV, first row a column index
``0..N-1``, each further row one trial sampled at 3 fps; radians and rad/s. A
project copy ships in ``spinner_lab/data/syncspinners`` (:func:`bundled_data_dir`).
The ``*_smooth`` series are one-revolution trailing means of the ``*_raw`` ones with
a per-trial window the files do not state; :func:`fit_trailing_window` recovers it.
The data sets load as :class:`~.pair.PairSeries` (with their fitted windows);
:mod:`.analyze` analyses them.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np
from spinner_common.phase import EXPERIMENT_FRAME_RATE_HZ, locked_mode, split_bistable

from .pair import PairSeries

FPS = EXPERIMENT_FRAME_RATE_HZ  # frames per second of the authors' recordings
BISTABILITY = ("Bistability/bistability_timetraj_raw.csv", "Bistability/bistability_timetraj_smooth.csv")
NON_IDENTICAL = ("phaselock", "phasedrift")
AMPLITUDE_DEATH = ("AmplitudeDeath/phases_amp_death.csv", "AmplitudeDeath/angvels_amp_death.csv")
_SPEED_MARKERS = ("_ang1_", "_ang2_", "angvels")


def bundled_data_dir() -> Path:
    """The project's copy of the authors' DataCollection."""
    return Path(str(files("spinner_lab") / "data" / "syncspinners"))


def is_authors_csv(path: Path) -> bool:
    """True when the file's first line is the column index 0,1,...,N-1."""
    try:
        with open(path, encoding="utf-8") as stream:
            first = stream.readline().strip().split(",")
    except (OSError, UnicodeDecodeError):
        return False
    return len(first) >= 2 and first == [str(k) for k in range(len(first))]


def read_authors_csv(path: str | Path) -> np.ndarray:
    """The trials of one authors' CSV as an array (trials, samples); ValueError on bad content."""
    path = Path(path)
    if not is_authors_csv(path):
        raise ValueError(f"{path}: not an authors' data file (first row must be the column index 0,1,...,N-1)")
    rows = []
    with open(path, encoding="utf-8") as stream:
        n = len(stream.readline().split(","))
        for line_no, line in enumerate(stream, start=2):
            if not line.strip():
                continue
            cells = line.strip().split(",")
            if len(cells) != n:
                raise ValueError(f"{path}: row {line_no} has {len(cells)} values, the index row {n}")
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                raise ValueError(f"{path}: row {line_no} holds a value that is not a number") from None
    if not rows:
        raise ValueError(f"{path}: no trials (only the index row)")
    data = np.array(rows)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: non-finite values")
    return data


def times_s(n: int) -> np.ndarray:
    """Sample times of an authors' series of ``n`` samples, s."""
    return np.arange(n) / FPS


def fit_trailing_window(raw: np.ndarray, smooth: np.ndarray) -> tuple[int, float]:
    """The trailing-mean window (samples) that best maps ``raw`` onto ``smooth``, and its max abs error."""
    raw = np.asarray(raw, dtype=float)
    smooth = np.asarray(smooth, dtype=float)
    if raw.shape != smooth.shape or raw.ndim != 1:
        raise ValueError(f"raw {raw.shape} and smooth {smooth.shape} must be equal-length 1-D series")
    # trailing means for every window at once (rows: window 1..T), as trailing_mean forms them
    c = np.concatenate([np.zeros(1), np.cumsum(raw)])
    k = np.arange(raw.size)
    lo = np.maximum(0, k[None, :] - np.arange(1, raw.size + 1)[:, None] + 1)
    means = (c[k + 1][None, :] - c[lo]) / (k[None, :] + 1 - lo)
    errors = np.max(np.abs(means - smooth[None, :]), axis=1)
    best = int(np.argmin(errors))
    return best + 1, float(errors[best])


def _phase_only(path: Path, smooth_path: Path | None) -> tuple[list[PairSeries], list[int | None]]:
    """Phase-only trials of one file, with windows fitted from a companion smoothed file."""
    raw = read_authors_csv(path)
    windows: list[int | None] = [None] * len(raw)
    if smooth_path is not None and smooth_path.exists():
        smooth = read_authors_csv(smooth_path)
        if smooth.shape == raw.shape:
            windows = [fit_trailing_window(r, s)[0] for r, s in zip(raw, smooth, strict=True)]
    series = [PairSeries(f"{path.stem}[{k}]", times_s(raw.shape[1]), row) for k, row in enumerate(raw)]
    return series, windows


def load_bistability(data_dir: Path) -> tuple[list[PairSeries], list[int | None]]:
    """The 16 trials of Fig. 2d (phi only) and their fitted one-revolution windows."""
    return _phase_only(Path(data_dir) / BISTABILITY[0], Path(data_dir) / BISTABILITY[1])


def load_non_identical(data_dir: Path, name: str) -> tuple[PairSeries, int | None]:
    """A non-identical pair of Fig. 6 ('phaselock' or 'phasedrift') with angles and speeds.

    The speed files hold forward differences (theta[k+1] - theta[k]) x fps, one sample
    fewer than phi: theta_1 is their running sum from 0, theta_2 = theta_1 + phi, and
    the speed at sample k is that of the interval ending there (sample 0: the first).
    The window is fitted from ``<name>_phase_smooth.csv`` when it exists.
    """
    if name not in NON_IDENTICAL:
        raise ValueError(f"non-identical data set: expected one of {NON_IDENTICAL}, got {name!r}")
    d = Path(data_dir) / "NonIdenticalTrials"
    phi = read_authors_csv(d / f"{name}_phase_raw.csv")[0]
    ang = np.stack([read_authors_csv(d / f"{name}_ang{k}_raw.csv")[0] for k in (1, 2)], axis=1)
    if ang.shape[0] != phi.size - 1:
        raise ValueError(f"{d}: {name} speeds have {ang.shape[0]} samples, expected {phi.size - 1} "
                         f"(phi has {phi.size})")
    theta_1 = np.concatenate([[0.0], np.cumsum(ang[:, 0]) / FPS])
    theta = np.column_stack([theta_1, theta_1 + phi])
    omega = np.vstack([ang[:1], ang])
    series = PairSeries(name, times_s(phi.size), phi, theta_rad=theta, omega_rad_s=omega)
    mismatch = float(np.max(np.abs(np.diff(theta[:, 1]) * FPS - ang[:, 1])))
    if mismatch > 1e-6:
        series.warnings.append(f"{name}: phi and the speeds disagree by up to {mismatch:.3g} rad/s")
    window = None
    smooth_path = d / f"{name}_phase_smooth.csv"
    if smooth_path.exists():
        window = fit_trailing_window(phi, read_authors_csv(smooth_path)[0])[0]
    return series, window


def load_amplitude_death(data_dir: Path) -> list[PairSeries]:
    """The 7 trials of Fig. 7a: phi and the pair's mean |speed| (omega as (T, 1))."""
    phases = read_authors_csv(Path(data_dir) / AMPLITUDE_DEATH[0])
    speeds = read_authors_csv(Path(data_dir) / AMPLITUDE_DEATH[1])
    if phases.shape != speeds.shape:
        raise ValueError(f"{data_dir}: amplitude-death phases {phases.shape} and speeds {speeds.shape} differ")
    return [PairSeries(f"amp_death[{k}]", times_s(p.size), p, omega_rad_s=w[:, None])
            for k, (p, w) in enumerate(zip(phases, speeds, strict=True))]


SWEEPS = {"distance_sweep": "DistanceSweep/distancesweep.csv", "frequency_sweep": "FrequencySweep/frequencysweep.csv"}


@dataclass(frozen=True)
class SweepPoint:
    """One spacing (mm) or frequency (Hz) of a sweep table: its mean phases (rad) and regime.

    ``regime``: 'bistable' (two rows whose means differ by more than pi/12, the paper's
    rule), else the mode of the mean phase (in-phase / anti-phase within pi/12 of 0 /
    pi/3, otherwise intermediate; several rows: 'mixed' unless they agree).
    """

    value: float
    mean_phases_rad: tuple[float, ...]
    std_rad: tuple[float, ...]
    regime: str


def read_sweep(path: str | Path) -> tuple[str, list[SweepPoint]]:
    """A sweep table (header ``mean phase angle,standard deviation,<variable>``): variable name and points."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as stream:
            header = [h.strip() for h in stream.readline().split(",")]
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable sweep table: {exc}") from None
    if len(header) != 3 or table.shape[1] != 3 or header[0] != "mean phase angle":
        raise ValueError(f"{path}: expected columns 'mean phase angle,standard deviation,<variable>', got {header}")
    points = []
    for value in sorted(set(table[:, 2])):
        rows = table[table[:, 2] == value]
        means = tuple(float(m) for m in rows[:, 0])
        split = split_bistable(np.array(means))
        if split.bistable:
            regime = "bistable"
        else:
            modes = {locked_mode(m) for m in means}
            regime = modes.pop() if len(modes) == 1 else "mixed"
        points.append(SweepPoint(float(value), means, tuple(float(x) for x in rows[:, 1]), regime))
    return header[2], points


@dataclass(frozen=True)
class AuthorsDataSet:
    """One data set of the authors' data: its records, their fitted windows (None: not known), its source."""

    series: list[PairSeries]
    windows: list[int | None]
    source: Path


def load_authors_csv(path: str | Path) -> AuthorsDataSet:
    """One authors' phase file (each row a trial), with its companions.

    Companions next to it are used: ``*_smooth.csv`` (fitted windows), the speed files
    of a non-identical pair, the speeds of the amplitude-death trials.
    """
    path = Path(path)
    if any(m in path.name for m in _SPEED_MARKERS):
        raise ValueError(f"{path}: holds angular speeds, not phase differences; give the matching phase file")
    if path.name.endswith("_smooth.csv"):
        raise ValueError(f"{path}: an already smoothed series; give the matching *_raw.csv file")
    for name in NON_IDENTICAL:
        if path.name == f"{name}_phase_raw.csv" and (path.parent / f"{name}_ang1_raw.csv").exists():
            pair, window = load_non_identical(path.parent.parent, name)
            return AuthorsDataSet([pair], [window], path)
    if path.name == Path(AMPLITUDE_DEATH[0]).name and (path.parent / Path(AMPLITUDE_DEATH[1]).name).exists():
        series = load_amplitude_death(path.parent.parent)
        return AuthorsDataSet(series, [None] * len(series), path)
    smooth = path.with_name(path.name[: -len("_raw.csv")] + "_smooth.csv") if path.name.endswith("_raw.csv") else None
    return AuthorsDataSet(*_phase_only(path, smooth), path)


def load_authors_data(data_dir: str | Path) -> dict[str, AuthorsDataSet]:
    """Every time-series data set of the DataCollection whose files exist.

    Names: ``bistability``, ``phaselock``, ``phasedrift``, ``amplitude_death``.
    """
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise ValueError(f"{data_dir}: not a directory of the authors' data")
    out: dict[str, AuthorsDataSet] = {}
    if (data_dir / BISTABILITY[0]).exists():
        out["bistability"] = AuthorsDataSet(*load_bistability(data_dir), data_dir / BISTABILITY[0])
    for name in NON_IDENTICAL:
        if (data_dir / "NonIdenticalTrials" / f"{name}_phase_raw.csv").exists():
            pair, window = load_non_identical(data_dir, name)
            out[name] = AuthorsDataSet([pair], [window], data_dir / "NonIdenticalTrials")
    if (data_dir / AMPLITUDE_DEATH[0]).exists():
        series = load_amplitude_death(data_dir)
        out["amplitude_death"] = AuthorsDataSet(series, [None] * len(series), data_dir / AMPLITUDE_DEATH[0])
    if not out:
        raise ValueError(f"{data_dir}: none of the authors' time-series files found (expected e.g. {BISTABILITY[0]})")
    return out


def is_authors_data_dir(path: Path) -> bool:
    """True for the authors' DataCollection directory (it holds ``Bistability/``)."""
    return path.is_dir() and (path / "Bistability").is_dir()
