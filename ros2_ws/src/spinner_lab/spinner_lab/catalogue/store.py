"""The catalogue file ``ROOT/catalogue.sqlite``: written by the writers, rebuilt from the directories, queried
read-only (ROS-free).

Concurrency: WAL journal (readers never block the writer) and a busy timeout of
:data:`BUSY_TIMEOUT_S`; every write is one ``BEGIN IMMEDIATE`` transaction, so two sessions
finishing at the same moment both get their rows (the second waits for the first). A
missing, corrupt or older catalogue is rebuilt from the directories with a one-line notice
on stderr (a corrupt file is kept beside it as ``catalogue.sqlite.corrupt``). Queries run on
a connection opened read-only (``mode=ro``, ``PRAGMA query_only``) with an authorizer that
allows reading only: nothing in a ``--where`` can write.
"""

from __future__ import annotations

import os
import sqlite3
import sys
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from .scan import Found, is_plan_dir, is_run_dir, read_path, session_dir_of, walk
from .schema import COLUMN_NAMES, ORDER, SCHEMA_VERSION, SESSION_COLUMNS, STEP_COLUMNS, VIEW, create_statements

CATALOGUE_NAME = "catalogue.sqlite"
BUSY_TIMEOUT_S = 30.0
"""How long a writer waits for another's transaction, s (a transaction takes milliseconds)."""
CORRUPT_SUFFIX = ".corrupt"
NOTICE = "spinner-lab catalogue:"


class QueryError(ValueError):
    """A ``--where`` or ``--columns`` the catalogue cannot run: the message names the columns."""


def notice(text: str) -> None:
    """One line on stderr (never on stdout, which carries the listings)."""
    print(f"{NOTICE} {text}", file=sys.stderr)


def catalogue_path(root: Path) -> Path:
    return Path(root) / CATALOGUE_NAME


def container_of(path: Path) -> Path:
    """The directory a session lives in: a plan attempt's and a plan's is the plan directory's parent, a
    calibration file's its directory."""
    session = session_dir_of(Path(path)).resolve()
    if session.is_file():
        return session.parent
    if is_run_dir(session) and is_plan_dir(session.parent):
        return session.parent.parent
    return session.parent


def shared_dirs() -> set[Path]:
    """Directories every user and program writes into (the filesystem root, the system's temporary directory):
    a catalogue there would collect every session below it, a test's or another user's included, so none is
    kept or looked for there."""
    return {Path("/"), Path(tempfile.gettempdir()).resolve()}


def catalogue_roots(path: Path) -> list[Path]:
    """Where a session's rows go: every directory above it that holds a catalogue (nearest first), or, when
    none does, the directory it lives in (:func:`container_of`); never a shared directory (:func:`shared_dirs`):
    a session written directly into one gets no row (a notice says so)."""
    container = container_of(path)
    shared = shared_dirs()
    own = []  # the container and its parents, up to (not into) the nearest shared directory
    for d in (container, *container.parents):
        if d in shared:
            break
        own.append(d)
    found = [d for d in own if catalogue_path(d).is_file()]
    return found or ([container] if container not in shared else [])


# --- connections -------------------------------------------------------------------------------------------
def _connect(path: Path) -> sqlite3.Connection:
    con = sqlite3.connect(path, timeout=BUSY_TIMEOUT_S, isolation_level=None)
    con.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
    return con


def _is_current(con: sqlite3.Connection) -> bool | None:
    """True: this code's schema; None: an empty file (new); False: another schema. DatabaseError if corrupt."""
    version = con.execute("PRAGMA user_version").fetchone()[0]
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master")}
    if version == 0 and not tables:
        return None
    return version == SCHEMA_VERSION and {"sessions", "steps", VIEW} <= tables


def _create(con: sqlite3.Connection) -> None:
    con.execute("PRAGMA journal_mode = WAL")
    con.execute("BEGIN IMMEDIATE")
    try:
        if con.execute("PRAGMA user_version").fetchone()[0] == 0:  # not created meanwhile by another process
            for statement in create_statements():
                con.execute(statement)
            con.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise


def _set_aside(path: Path, why: str) -> None:
    """Move a damaged or older catalogue aside (and its WAL files); a concurrent process may have done it."""
    try:
        os.replace(path, path.with_name(path.name + CORRUPT_SUFFIX))
    except FileNotFoundError:
        pass
    for side in ("-wal", "-shm"):
        path.with_name(path.name + side).unlink(missing_ok=True)
    notice(f"{path} {why}; rebuilding it from the session directories")


def open_catalogue(root: Path) -> tuple[sqlite3.Connection, bool]:
    """A read-write connection to ``ROOT/catalogue.sqlite`` and whether it must be (re)built from the directories
    (it was missing, corrupt or of another schema version)."""
    path = catalogue_path(root)
    rebuild = not path.is_file()
    for _attempt in range(2):
        con = _connect(path)
        try:
            current = _is_current(con)
            if current is False:
                con.close()
                _set_aside(path, f"has another layout than this version's (schema {SCHEMA_VERSION})")
                rebuild = True
                continue
            if current is None:
                _create(con)
            else:
                con.execute("PRAGMA journal_mode = WAL")
            return con, rebuild
        except sqlite3.DatabaseError as exc:
            con.close()
            _set_aside(path, f"is damaged ({exc})")
            rebuild = True
    raise sqlite3.DatabaseError(f"{path}: cannot be created")


def _write(con: sqlite3.Connection, read: Callable[[], Found], replace_all: bool = False) -> Found:
    """Write what ``read()`` finds, reading it inside the write transaction (so a rebuild cannot put back an older
    state of a session another writer has just indexed); returns it."""
    con.execute("BEGIN IMMEDIATE")
    try:
        found = read()
        if replace_all:
            con.execute("DELETE FROM sessions")
            con.execute("DELETE FROM steps")
        for row in found.sessions:
            con.execute(f"INSERT OR REPLACE INTO sessions ({', '.join(SESSION_COLUMNS)}) "
                        f"VALUES ({', '.join('?' * len(SESSION_COLUMNS))})", [row[c] for c in SESSION_COLUMNS])
        for plan, steps in found.plans.items():
            con.execute("DELETE FROM steps WHERE path = ?", (plan,))
            con.executemany(f"INSERT OR REPLACE INTO steps ({', '.join(STEP_COLUMNS)}) "
                            f"VALUES ({', '.join('?' * len(STEP_COLUMNS))})",
                            [[row[c] for c in STEP_COLUMNS] for row in steps])
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise
    return found


def _read_all(root: Path) -> Found:
    found = Found()
    for path in walk(root):
        one = read_path(root, path)
        found.sessions.extend(one.sessions)
        found.plans.update(one.plans)
    return found


# --- what the writers and the verb call -------------------------------------------------------------------
def rebuild(root: Path) -> Found:
    """Re-index everything under ``root`` from the directories (a deleted session disappears; paths are
    relative, so a moved root works); returns what was found."""
    root = Path(root)
    con, _ = open_catalogue(root)
    try:
        return _write(con, lambda: _read_all(root), replace_all=True)
    finally:
        con.close()


def ensure(root: Path) -> None:
    """Make sure ``ROOT/catalogue.sqlite`` exists and is sound, rebuilding it (with a notice) when not."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such directory")
    missing = not catalogue_path(root).is_file()
    con, must = open_catalogue(root)
    con.close()
    if must:
        found = rebuild(root)
        if missing:
            notice(f"no catalogue in {root}: built {catalogue_path(root)} from "
                   f"{len(found.sessions)} sessions and {sum(map(len, found.plans.values()))} plan steps")


def index_session(path: Path) -> list[Path]:
    """Add (or update) the rows of one session in every catalogue it belongs to (:func:`catalogue_roots`);
    the catalogue files written (none for a path that is no session, e.g. a bare bag directory). Errors
    propagate: writers call it through :func:`notify`."""
    found = read_path(container_of(path), Path(path).resolve())
    if not (found.sessions or found.plans):
        return []
    written = []
    roots = catalogue_roots(Path(path))
    if not roots:
        notice(f"{path} is directly in a shared directory ({container_of(Path(path))}): not catalogued; "
               "write sessions into a directory of their own to have them catalogued")
    for root in roots:
        created = not catalogue_path(root).is_file()
        con, must = open_catalogue(root)
        try:
            if must and not created:  # damaged or older: everything again, this session included
                con.close()
                rebuild(root)
            else:
                _write(con, lambda r=root: read_path(r, Path(path).resolve()))
                if created:
                    notice(f"new catalogue {catalogue_path(root)} (sessions written there before it: "
                           f"`spinner-lab sessions {root} --rebuild`)")
        finally:
            con.close()
        written.append(catalogue_path(root))
    return written


def notify(path: Path | str) -> None:
    """What a writer calls when its session is written: index it; a failure is a notice, never an error."""
    try:
        index_session(Path(path))
    except Exception as exc:  # the session is safe on disk; the catalogue can be rebuilt from it
        notice(f"could not index {path} ({type(exc).__name__}: {exc}); the session is intact: "
               f"`spinner-lab sessions ROOT --rebuild` adds it")


# --- queries --------------------------------------------------------------------------------------------------
_READ_ONLY_ACTIONS = {sqlite3.SQLITE_SELECT, sqlite3.SQLITE_READ, sqlite3.SQLITE_FUNCTION}


def _authorize(action: int, *_args: Any) -> int:
    return sqlite3.SQLITE_OK if action in _READ_ONLY_ACTIONS else sqlite3.SQLITE_DENY


def _read_only(root: Path) -> sqlite3.Connection:
    con = sqlite3.connect(f"{catalogue_path(root).resolve().as_uri()}?mode=ro", uri=True, timeout=BUSY_TIMEOUT_S)
    con.execute("PRAGMA query_only = ON")
    con.set_authorizer(_authorize)
    return con


def columns_help() -> str:
    return ", ".join(COLUMN_NAMES)


def check_columns(columns: Iterable[str]) -> list[str]:
    """The chosen columns, in order (QueryError naming the valid ones for an unknown one)."""
    chosen = [c.strip() for c in columns if c.strip()]
    unknown = [c for c in chosen if c not in COLUMN_NAMES]
    if unknown or not chosen:
        raise QueryError(f"--columns: unknown {', '.join(unknown) or '(none given)'}; the columns are: "
                         f"{columns_help()}")
    return chosen


def query(root: Path, columns: list[str], where: str | None = None) -> list[dict[str, Any]]:
    """The catalogue's rows (sessions and plan steps), newest first, restricted by ``where`` (an SQL expression on
    the column names); QueryError when it is malformed or tries anything but reading."""
    columns = check_columns(columns)
    ensure(root)
    sql = f"SELECT {', '.join(columns)} FROM {VIEW}"
    if where is not None and where.strip():
        sql += f" WHERE ({where})"
    con = _read_only(root)
    try:
        cursor = con.execute(f"{sql} {ORDER}")
        return [dict(zip(columns, row, strict=True)) for row in cursor]
    except (sqlite3.OperationalError, sqlite3.DatabaseError, sqlite3.Warning) as exc:
        what = "a query may only read the catalogue" if "not authorized" in str(exc) else str(exc)
        raise QueryError(f"--where {where!r}: {what}; the columns are: {columns_help()} "
                         f"(SQL syntax, e.g. \"frequency_hz = 90 and mode = 'anti-phase'\")") from None
    finally:
        con.close()
