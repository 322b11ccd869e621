"""The lab notebook: a catalogue of every session under a root, ``ROOT/catalogue.sqlite`` (ROS-free).

One row per session (run, plan attempt, commissioning, camera calibration) and one per finished
plan step, derived from the session directories, which stay the truth: the catalogue can be
deleted and rebuilt from them at any time (``spinner-lab sessions ROOT --rebuild``).

Why SQLite (and not DuckDB): it is in Python's standard library (no new dependency on the rig's
PC), its one file is read by every language and by pandas (``pandas.read_sql``) without this
code, and it is made for exactly this load: many small writes from separate processes (each
run, each plan step) with a journal (WAL) and a busy timeout that serialise them safely, and
queries over hundreds to thousands of rows. DuckDB's column store pays off for analytical scans
of millions of rows, and it allows only one writing process at a time, which two runs
finishing together would violate.

Writers call :func:`notify` (through :func:`spinner_common.session_hooks.session_written`)
when their session is written; ``spinner-lab sessions`` lists and queries
(:mod:`.sessions_cli`); :mod:`.schema` names the columns, :mod:`.scan` reads the directories,
:mod:`.store` holds the file.
"""

from .schema import COLUMN_NAMES, COLUMNS, DEFAULT_COLUMNS
from .store import CATALOGUE_NAME, QueryError, catalogue_roots, ensure, index_session, notify, query, rebuild

__all__ = [
    "CATALOGUE_NAME",
    "COLUMNS",
    "COLUMN_NAMES",
    "DEFAULT_COLUMNS",
    "QueryError",
    "catalogue_roots",
    "ensure",
    "index_session",
    "notify",
    "query",
    "rebuild",
]
