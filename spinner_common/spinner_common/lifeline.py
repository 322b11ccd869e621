"""A supervised process ends with its supervisor, however the supervisor dies (ROS-free).

Two layers, so that neither a SIGKILL of the supervisor nor a missed signal leaves
a node running unsupervised (on the rig: driving the shaker):

- the kernel's parent-death signal (Linux ``prctl(PR_SET_PDEATHSIG)``): the child
  gets SIGTERM (its clean shutdown) the moment the thread that started it exits.
  :func:`parent_death_preexec` sets it between fork and exec, so it covers every
  child whatever its code; :func:`die_with_supervisor` sets it again from inside a
  node, race-free (it checks that the supervisor is still its parent);
- the node's own watch (:func:`die_with_supervisor` starts it): once the parent pid
  is no longer the supervisor's (also where no parent-death signal exists), the
  process gets :data:`ORPHAN_EXIT_S` for its clean shutdown and then ends (SIGALRM
  from a kernel timer, so also when it hangs in a C call), so that no orphan outlives
  its supervisor by more than ~2 s.

The supervisor names itself to its children in :data:`SUPERVISOR_PID_ENV`; a node
started by hand (no such variable) is not affected.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import threading
import time
from collections.abc import Callable

SUPERVISOR_PID_ENV = "SPINNER_LAB_SUPERVISOR_PID"
"""Environment variable holding the pid of the supervisor that started this process."""

ORPHAN_EXIT_S = 1.0
"""Seconds an orphan (its supervisor died) has for its clean shutdown before it exits hard."""

WATCH_PERIOD_S = 0.1
"""Seconds between two looks at the parent pid."""

PR_SET_PDEATHSIG = 1
"""prctl option: the signal sent to this process when its parent thread exits (linux/prctl.h)."""


def _load_prctl() -> Callable[..., int] | None:
    """libc's prctl, resolved once (before any fork), or None off Linux."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):
        return None
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong]
    prctl.restype = ctypes.c_int
    return prctl


_PRCTL = _load_prctl()


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent exits; False where unsupported."""
    return _PRCTL is not None and _PRCTL(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0


def parent_death_preexec(parent_pid: int, sig: int = signal.SIGTERM) -> Callable[[], None]:
    """A ``subprocess.Popen(preexec_fn=...)`` that ties the child to ``parent_pid`` (this process).

    Runs in the child between fork and exec: sets the parent-death signal, then exits
    at once if the parent already died in between (the signal would never come).
    Only calls resolved before the fork are made, so it is safe in a threaded parent.
    """

    def preexec() -> None:
        set_parent_death_signal(sig)
        if os.getppid() != parent_pid:
            os._exit(1)

    return preexec


def supervisor_pid() -> int | None:
    """The pid of this process's supervisor, from :data:`SUPERVISOR_PID_ENV` (None if unsupervised)."""
    value = os.environ.get(SUPERVISOR_PID_ENV, "")
    return int(value) if value.isdigit() else None


def supervisor_gone(pid: int | None) -> bool:
    """True when ``pid`` (a supervisor) is set and is no longer this process's parent."""
    return pid is not None and os.getppid() != pid


def die_with_supervisor(sig: int = signal.SIGTERM, hard_exit_s: float = ORPHAN_EXIT_S) -> int | None:
    """In a supervised process: get ``sig`` when the supervisor dies, and exit hard ``hard_exit_s`` later.

    Returns the supervisor's pid (None if unsupervised: then nothing is set up).
    Raises SystemExit(1) if the supervisor is already gone.
    """
    pid = supervisor_pid()
    if pid is None:
        return None
    set_parent_death_signal(sig)
    if supervisor_gone(pid):
        raise SystemExit(1)
    signal.signal(signal.SIGALRM, signal.SIG_DFL)  # the kernel ends the process when the alarm goes off

    def watch() -> None:
        while not supervisor_gone(pid):
            time.sleep(WATCH_PERIOD_S)
        arm_orphan_deadline(pid, hard_exit_s)
        time.sleep(hard_exit_s + 1.0)
        os._exit(1)

    threading.Thread(target=watch, name="supervisor-watch", daemon=True).start()
    return pid


_deadline_armed = threading.Event()


def arm_orphan_deadline(pid: int | None, hard_exit_s: float = ORPHAN_EXIT_S) -> bool:
    """If ``pid`` (the supervisor) is gone: end this process ``hard_exit_s`` from now (once); True if armed.

    A kernel timer (SIGALRM, default action), not a Python one: it fires even while the
    main thread holds the GIL in a C call. Call it as early as the orphan is noticed (the
    watch thread does; a SIGTERM handler should too, the parent-death signal comes first).
    """
    if not supervisor_gone(pid):
        return False
    if not _deadline_armed.is_set():
        _deadline_armed.set()
        signal.setitimer(signal.ITIMER_REAL, hard_exit_s)
    return True
