"""The catalogue's tables and their columns: the one place that names them (ROS-free).

Two tables and the view that every query reads:

- ``sessions``: one row per session directory (a run, a plan attempt, a commissioning) or
  file (a camera calibration), keyed by its path relative to the catalogue's root;
- ``steps``: one row per finished plan step (a row of the plan's ``results.csv``), keyed by
  the plan directory and the step's label;
- ``catalogue``: both, one row each, with the union of the columns (NULL where a column does
  not apply). ``spinner-lab sessions --where`` and ``--columns`` use its column names.

Times are ISO 8601 UTC (``2026-12-21T18:11:48Z``), angles rad, frequencies Hz, accelerations g,
distances mm; a plan step's ``start_time`` is when its result was recorded (its end).
"""

from __future__ import annotations

from dataclasses import dataclass

SCHEMA_VERSION = 1
"""``PRAGMA user_version`` of a catalogue this code wrote; another one is rebuilt (with a notice)."""


@dataclass(frozen=True)
class Column:
    """A column: its name, SQLite type, meaning (units in the name) and which table holds it."""

    name: str
    type: str
    about: str
    table: str = "both"  # "sessions", "steps" or "both"


COLUMNS: tuple[Column, ...] = (
    Column("path", "TEXT", "session directory (or calibration file) relative to the root; a step's plan directory"),
    Column("kind", "TEXT", "run, plan attempt, plan step, commissioning or camera calibration"),
    Column("name", "TEXT", "the run's (or plan's) name"),
    Column("state", "TEXT", "complete; incomplete: its recording is not finished (a crash: `spinner-lab recover` "
                            "it); unanalysed: a run recorded but not analysed (stopped early, a node died)"),
    Column("start_time", "TEXT", "UTC start of the recording (a step: when its result was recorded)"),
    Column("duration_s", "REAL", "run time analysed or planned, s (simulated s in sim)"),
    Column("wall_s", "REAL", "wall-clock span of the recording, s", "sessions"),
    Column("run_mode", "TEXT", "sim, hardware or emulated (hardware with an emulated device)"),
    Column("rig", "TEXT", "the rig description's name"),
    Column("daq", "TEXT", "the shaker backend (drive hardware)"),
    Column("frequency_hz", "REAL", "drive frequency, Hz"),
    Column("gamma_g", "REAL", "peak bath acceleration set, g"),
    Column("n_spinners", "INTEGER", "spinners on the bath"),
    Column("spinners", "TEXT", "design and chirality of each spinner, e.g. main+1,main+1"),
    Column("d_mm", "REAL", "distance between spinners 1 and 2, mm"),
    Column("mode", "TEXT", "sync mode: in-phase, anti-phase, intermediate, drift, amplitude-death"),
    Column("mean_phase_rad", "REAL", "mean phase difference, folded into [0, pi/3], rad"),
    Column("drift_rate_rad_s", "REAL", "drift rate of the phase difference, rad/s"),
    Column("tracker_rms_rad", "REAL", "tracker minus ground truth, RMS, worst spinner, rad", "sessions"),
    Column("tracker_max_rad", "REAL", "tracker minus ground truth, max |error|, worst spinner, rad", "sessions"),
    Column("dropped_messages", "INTEGER", "messages the recorder dropped", "sessions"),
    Column("n_warnings", "INTEGER", "warnings of the analysis (or failed checks)", "sessions"),
    Column("warnings", "TEXT", "the warnings, separated by ' | '", "sessions"),
    Column("software_version", "TEXT", "spinner_lab version that wrote it"),
    Column("domain_id", "INTEGER", "ROS domain the session used", "sessions"),
    Column("graph_clean", "INTEGER", "1 when no node outside the session published on its topics", "sessions"),
    Column("interlock", "TEXT", "the interlock that stopped the run", "sessions"),
    Column("ok", "INTEGER", "commissioning / calibration: 1 when every check passed", "sessions"),
    Column("plan", "TEXT", "a plan attempt's plan directory", "sessions"),
    Column("report", "TEXT", "its report.html (or picture), relative to the root", "sessions"),
    Column("attempt", "TEXT", "the plan attempt that measured the step", "steps"),
    Column("step_index", "INTEGER", "the step's index in the plan", "steps"),
    Column("step", "TEXT", "the step's label", "steps"),
    Column("measure", "TEXT", "phase, free_speed or spin_down", "steps"),
    Column("settled", "INTEGER", "1 when the step settled before its hold", "steps"),
    Column("displacement_mm", "REAL", "peak bath displacement gamma / omega^2, mm", "steps"),
    Column("initial_phase_rad", "REAL", "phase difference the step started from, rad", "steps"),
    Column("d_over_lambda", "REAL", "spacing in capillary wavelengths", "steps"),
    Column("delta_omega_rad_s", "REAL", "free-speed difference, rad/s", "steps"),
    Column("std_phase_rad", "REAL", "standard deviation of the phase over the hold, rad", "steps"),
    Column("final_phase_rad", "REAL", "one-revolution mean phase at the end of the hold, rad", "steps"),
    Column("mean_speed_1_rad_s", "REAL", "mean |speed| of spinner 1 over the hold, rad/s", "steps"),
    Column("mean_speed_2_rad_s", "REAL", "mean |speed| of spinner 2 over the hold, rad/s", "steps"),
    Column("revolutions", "REAL", "revolutions held", "steps"),
    Column("tau_nu_1_s", "REAL", "spin-down time of spinner 1, s", "steps"),
    Column("tau_nu_2_s", "REAL", "spin-down time of spinner 2, s", "steps"),
    Column("result_json", "TEXT", "the step's whole results.csv row, as JSON", "steps"),
    Column("indexed_utc", "TEXT", "when the row was written"),
)

COLUMN_NAMES: tuple[str, ...] = tuple(c.name for c in COLUMNS)
SESSION_COLUMNS: tuple[str, ...] = tuple(c.name for c in COLUMNS if c.table in ("sessions", "both"))
STEP_COLUMNS: tuple[str, ...] = tuple(c.name for c in COLUMNS if c.table in ("steps", "both") and c.name != "kind")
DEFAULT_COLUMNS: tuple[str, ...] = ("path", "kind", "step", "start_time", "run_mode", "frequency_hz", "gamma_g",
                                    "d_mm", "mode", "mean_phase_rad", "state")
"""What ``spinner-lab sessions`` shows without ``--columns``."""

KINDS = ("run", "plan attempt", "plan step", "commissioning", "camera calibration")
STEP_KIND = "plan step"
VIEW = "catalogue"
ORDER = "ORDER BY start_time IS NULL, start_time DESC, path DESC, step_index DESC"
"""Newest first (rows without a time last); a plan's steps last to first."""


def _types(names: tuple[str, ...]) -> dict[str, str]:
    by_name = {c.name: c.type for c in COLUMNS}
    return {n: by_name[n] for n in names}


def create_statements() -> list[str]:
    """The DDL of an empty catalogue (idempotent)."""
    sessions = ", ".join(f"{n} {t}" for n, t in _types(SESSION_COLUMNS).items())
    steps = ", ".join(f"{n} {t}" for n, t in _types(STEP_COLUMNS).items())
    view_cols = []
    for c in COLUMNS:
        if c.name == "kind":
            view_cols.append(("kind", f"'{STEP_KIND}' AS kind"))
        else:
            view_cols.append((c.name, c.name if c.table in ("steps", "both") else f"NULL AS {c.name}"))
    from_sessions = ", ".join(c.name if c.table in ("sessions", "both") else f"NULL AS {c.name}" for c in COLUMNS)
    from_steps = ", ".join(expr for _, expr in view_cols)
    return [
        f"CREATE TABLE IF NOT EXISTS sessions ({sessions}, PRIMARY KEY (path))",
        f"CREATE TABLE IF NOT EXISTS steps ({steps}, PRIMARY KEY (path, step))",
        "CREATE INDEX IF NOT EXISTS sessions_start ON sessions (start_time)",
        f"CREATE VIEW IF NOT EXISTS {VIEW} AS SELECT {from_sessions} FROM sessions "
        f"UNION ALL SELECT {from_steps} FROM steps",
    ]
