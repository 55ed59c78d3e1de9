"""The one settings helper of every configuration (controller, experiment, fit, highway env, SUMO scenario,
ROS node): defaults merged with a user's config, typed checks, ``KEY=VALUE`` overrides and the one
``pass_time`` resolution.

Every bad value reads the same: ``<kind> setting '<name>' must be <what is allowed>, got <value>``,
``name`` as the user wrote it (dotted for a nested key: ``envelope.max_decel``); without a ``kind``
(a CLI flag, a function's argument) the message starts with the bare name. Stdlib and numpy only, so the
core imports it cheaply.
"""

from __future__ import annotations

import copy
import json
import math
import numbers
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np

from chicken_traffic.errors import ChickenInputError, shown

COORDINATE_LIMIT = 1e7
"""Largest coordinate magnitude accepted, in metres (keeps squared distances finite)."""
PASS_TIME_CHOICES = ("boxes", "bodies")
"""``pass_time`` words: "boxes" (as None) the controller's box default, "bodies" :func:`body_pass_time`."""


def _subject(name: str, kind: str) -> str:
    return f"{kind} setting {name!r}" if kind else name


def _refuse(name: str, kind: str, allowed: str, value: Any) -> ChickenInputError:
    return ChickenInputError(f"{_subject(name, kind)} must be {allowed}, got {shown(value)}")


def checked_keys(config: Any, defaults: Mapping[str, Any], kind: str, *, open_sections: Collection[str] = (), prefix: str = "") -> None:
    """``config``'s keys are settings of ``defaults``, a nested section's (a dict default) too, named
    ``section.key``; ``open_sections`` (dotted names) check their own keys elsewhere."""
    if not isinstance(config, Mapping):
        raise ChickenInputError(f"{_subject(prefix.rstrip('.'), kind) if prefix else f'the {kind} configuration'} "
                                f"must be a mapping of settings, got {shown(config)}")
    unknown = sorted(set(config) - set(defaults))
    if unknown and prefix.rstrip(".") not in open_sections:
        raise ChickenInputError(f"unknown {kind} setting(s) {', '.join(prefix + str(k) for k in unknown)}; "
                                f"allowed: {', '.join(prefix + k for k in defaults)}")
    for key, default in defaults.items():
        if isinstance(default, Mapping) and key in config:
            checked_keys(config[key], default, kind, open_sections=open_sections, prefix=f"{prefix}{key}.")


def merged_settings(defaults: Mapping[str, Any], config: Mapping[str, Any] | None, kind: str, *,
                    open_sections: Collection[str] = ()) -> dict[str, Any]:
    """A copy of ``defaults`` with ``config`` laid over it, nested sections key by key; a name that is not
    a setting is an error naming the allowed ones (see :func:`checked_keys`)."""
    checked_keys(config or {}, defaults, kind, open_sections=open_sections)
    return _laid_over(defaults, config or {})


def _laid_over(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    merged = copy.deepcopy(dict(base))
    for key, value in update.items():
        nested = isinstance(base.get(key), Mapping) and isinstance(value, Mapping)
        merged[key] = _laid_over(base[key], value) if nested else copy.deepcopy(value)
    return merged


def number_range(low: float, high: float, *, low_inclusive: bool = False, unit: str = "") -> str:
    """``(low, high] unit`` as the checks write it."""
    return f"{'[' if low_inclusive else '('}{low:g}, {high:g}]{f' {unit}' if unit else ''}"


def _float(value: Any) -> float:
    """``value`` as a float; NaN for what is not a real number (a bool, text) or too large for a float."""
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        try:
            return float(value)
        except OverflowError:
            pass
    return math.nan


def checked_number(name: str, value: Any, low: float, high: float, *, low_inclusive: bool = False, unit: str = "",
                   kind: str = "", optional: bool = False, words: Sequence[str] = ()) -> Any:
    """``value`` as a float in ``(low, high]`` (``[low, high]`` with ``low_inclusive``), else an error
    naming the setting, the value and the range; None passes where ``optional``, and so do ``words``
    (such as "period"), returned as they are.

    Booleans and text are not numbers; NaN, infinities and integers too large for a float (``10**400``)
    are outside every range.
    """
    if (optional and value is None) or (isinstance(value, str) and value in words):
        return value
    number = _float(value)
    if not ((low <= number if low_inclusive else low < number) and number <= high):
        others = [*(["None"] if optional else []), *(f"{word!r}" for word in words)]
        allowed = f"a number in {number_range(low, high, low_inclusive=low_inclusive, unit=unit)}{''.join(f' or {o}' for o in others)}"
        raise _refuse(name, kind, allowed, value)
    return number


def checked_integer(name: str, value: Any, low: int, high: int | None, *, kind: str = "", optional: bool = False) -> int | None:
    """``value`` as an int in ``[low, high]`` (``high`` None: no upper end; a bool or a float is not one);
    None passes where ``optional``."""
    if optional and value is None:
        return None
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral)
            or not low <= value <= (value if high is None else high)):
        span = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise _refuse(name, kind, f"an integer {span}{' or None' if optional else ''}", value)
    return int(value)


def checked_choice(name: str, value: Any, allowed: Sequence[str], *, kind: str = "") -> str:
    """``value`` when it is one of ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise _refuse(name, kind, f"one of {', '.join(allowed)}", value)
    return value


def checked_bool(name: str, value: Any, *, kind: str = "") -> bool:
    """``value`` when it is true or false (not 0 or 1)."""
    if not isinstance(value, (bool, np.bool_)):
        raise _refuse(name, kind, "true or false", value)
    return bool(value)


def checked_pair(name: str, value: Any, low: float, high: float, *, low_inclusive: bool = False, unit: str = "",
                 kind: str = "", strict: bool = False) -> tuple[float, float]:
    """``value`` as two numbers ``(a, b)`` in the range with ``a <= b`` (``a < b`` where ``strict``)."""
    span = number_range(low, high, low_inclusive=low_inclusive, unit=unit)
    allowed = f"a pair [low, high] of numbers in {span} with low {'<' if strict else '<='} high"
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence | np.ndarray) or len(value) != 2:
        raise _refuse(name, kind, allowed, value)
    a, b = (_float(v) for v in value)
    inside = [(low <= v if low_inclusive else low < v) and v <= high for v in (a, b)]
    if not (all(inside) and (a < b if strict else a <= b)):
        raise _refuse(name, kind, allowed, value)
    return a, b


def body_pass_time(
    vehicle_length: float, vehicle_width: float, pedestrian_size: float, vehicle_fast_speed: float, pedestrian_fast_speed: float
) -> float:
    """A ``pass_time`` from the agents' bodies rather than their boxes (metres, m/s, result in seconds).

    The vehicle's body covers the pedestrian's path for ``(vehicle_length + pedestrian_size) /
    vehicle_fast_speed``, centred on the moment its centre reaches the conflict point; the
    pedestrian's covers the vehicle's path for ``(vehicle_width + pedestrian_size) /
    pedestrian_fast_speed``. The two windows overlap, so the bodies can touch, when the arrival
    times differ by less than half the sum of the two.
    """
    for name, value in (("vehicle_length", vehicle_length), ("vehicle_width", vehicle_width), ("pedestrian_size", pedestrian_size),
                        ("vehicle_fast_speed", vehicle_fast_speed), ("pedestrian_fast_speed", pedestrian_fast_speed)):
        checked_number(name, value, 0.0, COORDINATE_LIMIT)
    return ((vehicle_length + pedestrian_size) / vehicle_fast_speed + (vehicle_width + pedestrian_size) / pedestrian_fast_speed) / 2


def pass_time(value: Any, *, boxes: tuple[float, float, float, float], bodies: tuple[float, float, float, float, float] | None,
              high: float, name: str = "pass_time", kind: str = "") -> float:
    """Seconds of the arrival-time gap below which a game is played, from a setting ``value``: a number of
    seconds in ``(0, high]``; None or "boxes": the controller's box default, the time the slower agent
    takes to cross one box of its own at FAST, from ``boxes = (vehicle_box, vehicle_fast_speed,
    pedestrian_box, pedestrian_fast_speed)``; "bodies": :func:`body_pass_time` of ``bodies =
    (vehicle_length, vehicle_width, pedestrian_size, vehicle_fast_speed, pedestrian_fast_speed)``, where
    the caller knows its bodies (None: "bodies" is refused)."""
    if value is None or (isinstance(value, str) and value == "boxes"):
        vehicle_box, vehicle_speed, pedestrian_box, pedestrian_speed = boxes
        return max(vehicle_box / vehicle_speed, pedestrian_box / pedestrian_speed)
    if isinstance(value, str) and value == "bodies" and bodies is not None:
        return body_pass_time(*bodies)
    words = PASS_TIME_CHOICES if bodies is not None else PASS_TIME_CHOICES[:1]
    return checked_number(name, value, 0.0, high, unit="s", kind=kind, optional=True, words=words)  # here only numbers pass


def parse_setting(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of a ``--set`` option: VALUE read as JSON (numbers, true/false, null, lists),
    else kept as text for the settings' own validation to judge."""
    key, separator, value = text.partition("=")
    if not separator or not key:
        raise ChickenInputError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value
