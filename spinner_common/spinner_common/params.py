"""A declared node parameter, ROS-free: name, default, description, range, allowed values.

Nodes declare their ParamSpecs through :func:`spinner_common.node_utils.declare_parameters`;
the run checks a run description against the very same specs before any process starts
(:func:`section_values`), and reports every problem at once (:class:`ConfigError`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any


class ConfigError(ValueError):
    """Every problem found in a configuration, one line each (``str`` joins them with newlines)."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(dict.fromkeys(problems))  # in order, each once
        super().__init__("\n".join(self.problems))


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    return type(value).__name__


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter: name, default, description, optional range [lo, hi] and allowed values.

    For a list parameter the range and ``choices`` apply to each element.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    choices: tuple[Any, ...] | None = None

    def descriptor(self):
        """The rcl_interfaces ParameterDescriptor (with range) ROS tools show for this parameter."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        desc = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.choices is not None:
            desc.additional_constraints = f"one of {', '.join(map(str, self.choices))}"
        if self.lo is not None and self.hi is not None and not isinstance(self.default, bool):
            if isinstance(self.default, int):
                desc.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=0)]
            elif isinstance(self.default, float):
                desc.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi))]
        return desc

    def item_spec(self) -> ParamSpec:
        """The spec of one element of this list parameter (its first default element, same range and choices)."""
        if not isinstance(self.default, (list, tuple)) or not self.default:
            raise ValueError(f"{self.name} is not a list parameter with a default element")
        return dataclasses.replace(self, default=self.default[0])

    def range_text(self) -> str:
        """The range as users read it, e.g. ``[0.0, 5.0]`` or ``>= 0.001``."""
        if self.lo is not None and self.hi is not None:
            return f"[{self.lo}, {self.hi}]"
        return f">= {self.lo}" if self.lo is not None else f"<= {self.hi}"

    def _element_problem(self, key: str, value: Any) -> str | None:
        if isinstance(value, float) and not math.isfinite(value):
            return f"{key} must be finite, got {value}"
        if self.choices is not None and value not in self.choices:
            return f"{key} = {value!r} is not one of {', '.join(map(repr, self.choices))}"
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
                return f"{key} = {value} is outside its range {self.range_text()}"
        return None

    def check(self, value: Any, key: str | None = None) -> str | None:
        """Why ``value`` is unacceptable, or None when it is fine (NaN, out-of-range, not allowed: refused).

        ``key`` is the name shown in the reason (default: the parameter's name).
        """
        key = key or self.name
        if isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                problem = self._element_problem(f"{key}[{i}]", item)
                if problem:
                    return problem
            return None
        return self._element_problem(key, value)

    def coerce(self, value: Any, key: str | None = None) -> Any:
        """``value`` as this parameter's type (an integer where a number is declared becomes a float).

        Raises ValueError naming ``key`` (default: the parameter's name) for a value of the wrong type.
        """
        key = key or self.name
        default = self.default
        if isinstance(default, (list, tuple)):
            if not isinstance(value, (list, tuple)):
                raise ValueError(f"{key} must be a list, got {value!r}")
            if not default:
                return list(value)
            element = self.item_spec()
            return [element.coerce(v, f"{key}[{i}]") for i, v in enumerate(value)]
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, int):
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif isinstance(default, float):
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            value = float(value) if ok else value
        else:
            ok = isinstance(value, type(default))
        if not ok:
            raise ValueError(f"{key} must be {_type_name(default)}, got {value!r}")
        return value


def checked_value(spec: ParamSpec, value: Any, key: str) -> tuple[Any, str | None]:
    """(``value`` as ``spec``'s type, None) if acceptable, else (None, why: one line naming ``key``)."""
    try:
        typed = spec.coerce(value, key)
    except ValueError as exc:
        return None, str(exc)
    problem = spec.check(value, key)  # the value as written in the reason
    return (None, problem) if problem else (typed, None)


def section_values(
    section: str, raw: Any, specs: Sequence[ParamSpec], keys: Mapping[str, str] | None = None
) -> tuple[dict[str, Any], list[str]]:
    """Check one section of a run description against the parameters it sets.

    ``raw`` is the section as written (a mapping, or None for an absent section);
    ``keys`` maps each key the section may hold to the parameter it sets (default: the
    parameters' own names). Returns ({parameter name: typed value} of the keys given,
    [every problem, one line each, naming ``section.key``, the value and the range]).
    """
    by_name = {s.name: s for s in specs}
    keys = dict(keys) if keys is not None else {name: name for name in by_name}
    if raw is None:
        return {}, []
    if not isinstance(raw, Mapping):
        return {}, [f"{section} must be a mapping, got {raw!r}"]
    values: dict[str, Any] = {}
    problems: list[str] = []
    for key, value in raw.items():
        where = f"{section}.{key}"
        if key not in keys:
            problems.append(f"{where}: unknown key (known: {', '.join(sorted(keys))})")
            continue
        spec = by_name[keys[key]]
        typed, problem = checked_value(spec, value, where)
        if problem:
            problems.append(problem)
        else:
            values[spec.name] = typed
    return values, problems
