"""Scheduled injections, as written by users: ``NAME@SECONDS[:key=value,...]`` (ROS-free).

The node's ``inject`` parameter and the CLI's ``--inject`` option take this form, e.g.
``accel_loss@30`` or ``gain_step@20:fraction=0.05``; the names are the simulated plant's
hooks (``shaker_bridge.backends.sim.SIM_HOOKS``) and, on the CLI, its own events.
"""

from __future__ import annotations


def parse_injection(text: str) -> tuple[str, float, dict[str, float]]:
    """``NAME@SECONDS[:key=value,...]`` -> (name, seconds, params); ValueError naming the text."""
    head, _, opts = text.partition(":")
    name, sep, when = head.partition("@")
    try:
        if not sep:
            raise ValueError
        t_s = float(when)
        params = {}
        for item in filter(None, opts.split(",")):
            k, eq, v = item.partition("=")
            if not eq:
                raise ValueError
            params[k.strip()] = float(v)
    except ValueError:
        raise ValueError(f"injection {text!r}: expected NAME@SECONDS[:key=value,...]") from None
    return name.strip(), t_s, params
