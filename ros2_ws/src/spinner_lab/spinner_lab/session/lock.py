"""The lock of a session being written: which process writes it, so nobody rewrites a live recording.

The writer creates ``recording.lock`` in the bag directory when it opens the session and
removes it when it finishes or gives up. The lock names the writer by host, boot, pid and
the process's start time (so a reused pid is not mistaken for the writer). A lock whose
process is gone (the writer was killed) is stale: ``recover`` accepts it and removes it.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from .paths import LOCK_FILENAME

ALIVE, DEAD, UNKNOWN = "alive", "dead", "unknown"
_BOOT_ID = Path("/proc/sys/kernel/random/boot_id")


class SessionLockedError(ValueError):
    """The session is being written by a live process (or one this host cannot check)."""


def _start_ticks(pid: int) -> int:
    """The process's start time in clock ticks since boot (0 where /proc does not tell)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0
    return int(stat.rsplit(")", 1)[1].split()[19])


def _boot_id() -> str:
    try:
        return _BOOT_ID.read_text().strip()
    except OSError:
        return ""


@dataclass(frozen=True)
class WriterLock:
    """Who writes a session: host, boot id, pid and its start time (ticks since boot), and since when."""

    pid: int
    start_ticks: int
    boot_id: str
    host: str
    started: str

    @classmethod
    def of_this_process(cls) -> WriterLock:
        return cls(pid=os.getpid(), start_ticks=_start_ticks(os.getpid()), boot_id=_boot_id(),
                   host=socket.gethostname(), started=time.strftime("%Y-%m-%dT%H:%M:%S%z"))

    def state(self) -> str:
        """ALIVE if the writing process still runs, DEAD if it is gone, UNKNOWN if on another host."""
        if self.host != socket.gethostname():
            return UNKNOWN
        if self.pid <= 0:
            return DEAD  # an unreadable lock
        if self.boot_id and self.boot_id != _boot_id():
            return DEAD  # the machine rebooted since
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return DEAD
        except PermissionError:
            pass  # exists, owned by someone else
        ticks = _start_ticks(self.pid)
        return DEAD if self.start_ticks and ticks and ticks != self.start_ticks else ALIVE

    def describe(self) -> str:
        return f"pid {self.pid} on {self.host}, since {self.started}"


def read_lock(bag_dir: Path) -> WriterLock | None:
    """The lock of ``bag_dir`` (None if there is none; an unreadable lock counts as a dead writer's)."""
    path = Path(bag_dir) / LOCK_FILENAME
    try:
        node = yaml.safe_load(path.read_text(encoding="utf-8"))
        return WriterLock(pid=int(node["pid"]), start_ticks=int(node["start_ticks"]), boot_id=str(node["boot_id"]),
                          host=str(node["host"]), started=str(node["started"]))
    except FileNotFoundError:
        return None
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return WriterLock(pid=0, start_ticks=0, boot_id="", host=socket.gethostname(), started="?")


def acquire_lock(bag_dir: Path) -> Path:
    """Create the lock of this process in ``bag_dir``; FileExistsError if a live writer holds it."""
    path = Path(bag_dir) / LOCK_FILENAME
    held = read_lock(bag_dir)
    if held is not None:
        if held.state() != DEAD:
            raise FileExistsError(f"{bag_dir}: being written by {held.describe()}")
        path.unlink(missing_ok=True)
    with open(path, "x", encoding="utf-8") as f:
        yaml.safe_dump(asdict(WriterLock.of_this_process()), f, sort_keys=False)
    return path


def check_not_being_written(bag_dir: Path) -> WriterLock | None:
    """Raise SessionLockedError if a live writer holds ``bag_dir``; else its stale lock (or None)."""
    held = read_lock(bag_dir)
    if held is None or held.state() == DEAD:
        return held
    lock = Path(bag_dir) / LOCK_FILENAME
    if held.state() == UNKNOWN:
        raise SessionLockedError(f"{bag_dir}: locked by a writer on another host ({held.describe()}); "
                                 f"if that recorder has stopped, delete {lock} and run recover again")
    raise SessionLockedError(f"{bag_dir}: still being recorded by {held.describe()}; stop that recorder "
                             f"(Ctrl-C, or kill -INT {held.pid}) before recovering")
