"""bluesky suspenders of a plan: wait while the shaker is in FAULT or a spinner is LOST.

bluesky's ``SuspendBoolHigh`` watches a flag; :class:`ConditionFlag` is that flag (the
subscribe/clear_sub interface suspenders use), set by a watcher thread polling the ROS link.
A suspended plan resumes ``resume_after_s`` after the condition clears, from the start of
the step it was in (bluesky rewinds to the step's checkpoint); a condition that lasts longer
than ``abort_after_s`` stops the plan.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from bluesky.suspenders import SuspendBoolHigh

from spinner_lab.plans.ros_link import RosLink

POLL_S = 0.2
"""Wall seconds between looks at the conditions."""


class ConditionFlag:
    """A boolean condition with the subscription interface bluesky's suspenders expect."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.value = False
        self._subs: list[Callable[..., Any]] = []
        self._lock = threading.Lock()

    def subscribe(self, callback: Callable[..., Any], event_type: Any = None, run: bool = True) -> None:
        """Call ``callback(value=...)`` on every change (and now, when ``run``)."""
        with self._lock:
            self._subs.append(callback)
        if run:
            callback(value=self.value)

    def clear_sub(self, callback: Callable[..., Any]) -> None:
        """Stop calling ``callback``."""
        with self._lock:
            if callback in self._subs:
                self._subs.remove(callback)

    def get(self) -> bool:
        """The condition now."""
        return self.value

    def put(self, value: bool) -> None:
        """Set the condition; subscribers hear of a change."""
        if value == self.value:
            return
        self.value = value
        with self._lock:
            subs = list(self._subs)
        for cb in subs:
            cb(value=value)


def install_suspenders(RE, link: RosLink, settings: dict[str, Any], request_stop: Callable[[str], None]) -> None:
    """Install the plan's suspenders on ``RE`` and start their watcher (a daemon thread)."""
    conditions: dict[str, tuple[ConditionFlag, Callable[[], bool]]] = {}
    if settings["shaker_fault"]:
        conditions["shaker FAULT"] = (ConditionFlag("shaker_fault"),
                                      lambda: (s := link.shaker()) is not None and s.state == "FAULT")
    if settings["spinner_lost"]:
        conditions["spinner LOST"] = (ConditionFlag("spinner_lost"), link.spinner_lost)
    for what, (flag, _) in conditions.items():
        RE.install_suspender(SuspendBoolHigh(flag, sleep=settings["resume_after_s"],
                                             tripped_message=f"{what}: the plan waits until it clears"))
    limit = settings["abort_after_s"]

    def watch() -> None:
        since: dict[str, float] = {}
        while True:
            time.sleep(POLL_S)
            for what, (flag, test) in conditions.items():
                active = bool(test())
                if active != flag.get():
                    link.interruptions += int(not active)  # counted when cleared: the plan is held until then
                    link.publish_event({"event": "suspended" if active else "cleared", "reason": what,
                                        "run_time_s": link.now_s()})
                flag.put(active)
                if not active:
                    since.pop(what, None)
                    continue
                since.setdefault(what, time.monotonic())
                if time.monotonic() - since[what] > limit:
                    request_stop(f"{what} for more than {limit:.0f} s")
                    return

    threading.Thread(target=watch, name="plan-suspenders", daemon=True).start()
