"""Live synchronisation state of a spinner pair, frame by frame (ROS-free).

At every frame the monitor reports what ``spinner-lab analyze`` would report of the
record received so far: it keeps the usable frames as the analysis selects them
(both spinners present, no LOST spinner, finite values, unwrap resets stitched
modulo 2 pi/3) and evaluates the prefix with the analysis itself
(:func:`spinner_lab.analysis.pair.analyze_pair`, i.e. the one-revolution trailing
mean, folding and classification of :mod:`spinner_common.phase`). So the last
estimate of a session equals its offline analysis, to rounding.

Why the frames are kept here instead of re-running
:func:`spinner_lab.analysis.states.pair_from_states` on every frame: that function
builds its arrays in Python from every message, 6 ms per call at 600 frames and
57 ms at 10 000 (quadratic over a run); appending one row costs microseconds and
the numpy analysis of the prefix 0.7-1.6 ms. The selection rules are the same and a
test checks the two give identical series on a recorded session.
Units: seconds, radians, rad/s; stamps in integer nanoseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from spinner_common.phase import DEATH_FRACTION, MODE_TOLERANCE_RAD, classify, fold_phase
from spinner_common.status import SpinnerStatus

from spinner_lab.analysis.network import frame_angles, order_parameter
from spinner_lab.analysis.pair import DEATH_WINDOW_S, PairSeries, analyze_pair
from spinner_lab.analysis.states import StateSample, _stitch_resets

MODES = ("unknown", "in-phase", "anti-phase", "intermediate", "drift", "amplitude-death")
"""Mode names in the order of SyncState's MODE_* codes (0 = unknown: too few frames yet)."""
MIN_SAMPLES = 4  # the analysis needs at least 4 samples


@dataclass(frozen=True)
class SyncThresholds:
    """Classification thresholds; the defaults are the offline analysis' own.

    ``mode_tolerance_rad``: a locked pair within this of 0 (pi/3) is in-phase (anti-phase);
    ``death_fraction`` / ``death_window_s``: amplitude death when the mean speed over the
    last ``death_window_s`` seconds is below this fraction of the highest such mean;
    ``tail_fraction``: the part of the record the drift test and the slope use.
    """

    mode_tolerance_rad: float = MODE_TOLERANCE_RAD
    death_fraction: float = DEATH_FRACTION
    death_window_s: float = DEATH_WINDOW_S
    tail_fraction: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{f.name} must be a positive finite number, got {value!r}")
        if self.tail_fraction > 1.0:
            raise ValueError(f"tail_fraction must be in (0, 1], got {self.tail_fraction!r}")


@dataclass(frozen=True)
class SyncEstimate:
    """The pair's state at one frame (see spinner_interfaces/msg/SyncState.msg for each field)."""

    stamp_ns: int
    spinner_ids: tuple[int, int]
    phi_rad: float
    phi_mean_rad: float
    phi_std_rad: float
    phi_mean_folded_rad: float
    mean_phase_rad: float
    mean_speed_rad_s: float
    drift_rate_rad_s: float
    window_samples: int
    revolution_speed_rad_s: float
    sample_count: int
    duration_s: float
    mode: str
    mode_since_ns: int
    order_parameter: float = math.nan
    order_parameter_mean: float = math.nan
    order_parameter_spinners: int = 0

    @property
    def mode_code(self) -> int:
        return MODES.index(self.mode)


def estimate(series: PairSeries, thresholds: SyncThresholds = SyncThresholds(),
             window_samples: int | None = None) -> dict[str, float | int | str]:
    """The analysis of one record (its end), with ``thresholds``: the quantities of :class:`SyncEstimate`.

    With the default thresholds this is :func:`analyze_pair` itself; other thresholds
    re-classify with the window analyze_pair chose.
    """
    result = analyze_pair(series, window_samples)
    phi = series.phi_rad
    w = result.window_samples
    mode, mean_phase, drift, speed = result.mode, result.mean_phase_rad, result.drift_rate_rad_s, \
        result.mean_speed_rad_s
    if thresholds != SyncThresholds():
        has_speeds = series.omega_rad_s is not None
        speeds = series.omega_rad_s if has_speeds else np.full((phi.size, 1), result.revolution_speed_rad_s)
        cls = classify(series.t_s, phi, speeds,
                       reference_speed_rad_s=None if has_speeds else result.revolution_speed_rad_s,
                       revolution_speed_rad_s=2.0 * math.pi / (w * series.dt_s),
                       tail_fraction=thresholds.tail_fraction, death_fraction=thresholds.death_fraction,
                       death_window_s=thresholds.death_window_s, mode_tolerance_rad=thresholds.mode_tolerance_rad)
        mode, mean_phase, drift = cls.mode, cls.mean_phase_rad, cls.drift_rate_rad_s
        speed = cls.mean_speed_rad_s if has_speeds else math.nan
    mean = float(result.phi_smooth_rad[-1])
    return {
        "phi_rad": float(phi[-1]), "phi_mean_rad": mean, "phi_std_rad": float(np.std(phi[-w:])),
        "phi_mean_folded_rad": float(fold_phase(mean)), "mean_phase_rad": mean_phase, "mean_speed_rad_s": speed,
        "drift_rate_rad_s": drift, "window_samples": w, "revolution_speed_rad_s": result.revolution_speed_rad_s,
        "sample_count": result.n_samples, "duration_s": result.duration_s, "mode": mode,
    }


@dataclass
class PairRecord:
    """The usable frames of one pair so far, selected as the session analysis selects them.

    ``add`` takes one decoded spinners/state frame; frames without both spinners, with a
    LOST one or with non-finite values are left out (and counted); a frame whose stamp
    repeats the last one replaces it, an older one is left out.
    """

    spinner_ids: tuple[int, int]
    free_speed_rad_s: float | None = None
    stamps_ns: list[int] = field(default_factory=list)
    rows: list[tuple[float, float, float, float, bool, bool]] = field(default_factory=list)
    skipped: int = 0

    def add(self, sample: StateSample) -> bool:
        """Append a frame; True when it was usable."""
        a, b = (sample.spinners.get(i) for i in self.spinner_ids)
        if a is None or b is None or SpinnerStatus.LOST in (a[2], b[2]) \
                or not all(math.isfinite(v) for v in (a[0], a[1], b[0], b[1])):
            self.skipped += 1
            return False
        row = (a[0], b[0], a[1], b[1], a[3], b[3])
        if self.stamps_ns and sample.stamp_ns <= self.stamps_ns[-1]:
            if sample.stamp_ns < self.stamps_ns[-1]:
                self.skipped += 1
                return False
            self.rows[-1] = row
            return True
        self.stamps_ns.append(sample.stamp_ns)
        self.rows.append(row)
        return True

    def __len__(self) -> int:
        return len(self.stamps_ns)

    def series(self) -> PairSeries:
        """The record so far as the analysis' pair series (needs at least 4 frames)."""
        stamps = np.array(self.stamps_ns, dtype=np.int64)
        data = np.array(self.rows, dtype=float)
        t_s = (stamps - stamps[0]) / 1e9
        theta = data[:, 0:2].copy()
        omega = data[:, 2:4].copy()
        if not np.any(omega):
            omega = np.gradient(theta, t_s, axis=0)
        _stitch_resets(theta, omega, t_s, data[:, 4:6].astype(bool))
        return PairSeries("sync", t_s, theta[:, 1] - theta[:, 0], theta_rad=theta, omega_rad_s=omega,
                          free_speed_rad_s=self.free_speed_rad_s, spinner_ids=self.spinner_ids)


class SyncMonitor:
    """Frame-by-frame synchronisation state of one pair (see the module docstring).

    ``spinner_ids``: the pair (phi = theta_ids[1] - theta_ids[0]); None takes the two
    lowest ids of the first frame holding at least two spinners.
    ``window_samples``: a fixed trailing-mean window (None: one revolution, as analyze).
    """

    def __init__(self, thresholds: SyncThresholds = SyncThresholds(), spinner_ids: tuple[int, int] | None = None,
                 free_speed_rad_s: float | None = None, window_samples: int | None = None) -> None:
        if spinner_ids is not None and (len(spinner_ids) != 2 or spinner_ids[0] == spinner_ids[1]):
            raise ValueError(f"spinner_ids must be two different ids, got {spinner_ids!r}")
        if window_samples is not None and window_samples < 1:
            raise ValueError(f"window_samples must be >= 1, got {window_samples!r}")
        self.thresholds = thresholds
        self.window_samples = window_samples
        self._free_speed = free_speed_rad_s
        self.record: PairRecord | None = None if spinner_ids is None else PairRecord(tuple(spinner_ids),
                                                                                   free_speed_rad_s)
        self._mode = "unknown"
        self._since_ns: int | None = None
        self._order_ids: tuple[int, ...] | None = None
        self._order = (math.nan, 0.0, 0)  # R at the last frame holding every spinner, sum of R, such frames

    def add(self, sample: StateSample) -> SyncEstimate | None:
        """Take one frame; the state after it, or None when the frame was not usable."""
        if self.record is None:
            if len(sample.spinners) < 2:
                return None
            ids = sorted(sample.spinners)[:2]
            self.record = PairRecord((ids[0], ids[1]), self._free_speed)
        self._add_order(sample)
        if not self.record.add(sample):
            return None
        return self._estimate(sample.stamp_ns)

    def _add_order(self, sample: StateSample) -> None:
        """R(t) of the frame (:func:`spinner_lab.analysis.network.order_parameter`) over every id seen so far.

        As offline, only frames holding all of them usable count; an id seen for the first time restarts
        the mean (no earlier frame held it), so the last mean is the session analysis' ``order_parameter``.
        """
        seen = set(self._order_ids or ())
        if not set(sample.spinners) <= seen:
            self._order_ids = tuple(sorted(seen | set(sample.spinners)))
            self._order = (math.nan, 0.0, 0)
        theta = frame_angles(sample, self._order_ids)
        if theta is not None:
            r = float(order_parameter(theta))
            self._order = (r, self._order[1] + r, self._order[2] + 1)

    def _estimate(self, stamp_ns: int) -> SyncEstimate:
        rec = self.record
        if len(rec) < MIN_SAMPLES:
            a, b = rec.rows[-1][0], rec.rows[-1][1]
            values = {"phi_rad": b - a, "phi_mean_rad": math.nan, "phi_std_rad": math.nan,
                      "phi_mean_folded_rad": math.nan, "mean_phase_rad": math.nan, "mean_speed_rad_s": math.nan,
                      "drift_rate_rad_s": math.nan, "window_samples": 0, "revolution_speed_rad_s": math.nan,
                      "sample_count": len(rec), "duration_s": (stamp_ns - rec.stamps_ns[0]) / 1e9, "mode": "unknown"}
        else:
            values = estimate(rec.series(), self.thresholds, self.window_samples)
        if values["mode"] != self._mode or self._since_ns is None:
            self._mode, self._since_ns = str(values["mode"]), stamp_ns
        r, total, count = self._order
        return SyncEstimate(stamp_ns=stamp_ns, spinner_ids=rec.spinner_ids, mode_since_ns=self._since_ns,
                            order_parameter=r, order_parameter_mean=total / count if count else math.nan,
                            order_parameter_spinners=len(self._order_ids or ()), **values)
