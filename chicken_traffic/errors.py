"""The package's one exception type for bad input, the one check every settings dict passes and the
one check of a number's range."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np


class ChickenInputError(ValueError):
    """A parameter or an input is outside what the model allows; the message names it."""


def merged_settings(defaults: Mapping[str, Any], config: Mapping[str, Any] | None, kind: str) -> dict[str, Any]:
    """``defaults`` updated with ``config``; a name that is not a setting is an error naming the allowed ones."""
    settings = dict(defaults)
    unknown = sorted(set(config or {}) - set(settings))
    if unknown:
        raise ChickenInputError(f"unknown {kind} setting(s) {', '.join(unknown)}; allowed: {', '.join(settings)}")
    settings.update(config or {})
    return settings


def shown(value: Any, limit: int = 40) -> str:
    """``repr(value)`` cut to ``limit`` characters, so that ``10**400`` does not fill the error line."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 3]}..."


def checked_number(name: str, value: Any, low: float, high: float, *, low_inclusive: bool = False, unit: str = "") -> float:
    """``value`` as a float in ``(low, high]`` (``[low, high]`` with ``low_inclusive``), else an error
    naming ``name``, the value and the range.

    The one check of a numeric input: booleans and text are not numbers; NaN, infinities and integers
    too large for a float (``10**400``) are outside every range.
    """
    span = f"{'[' if low_inclusive else '('}{low:g}, {high:g}]{f' {unit}' if unit else ''}"
    number = math.nan
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        try:
            number = float(value)
        except OverflowError:
            pass
    if not ((low <= number if low_inclusive else low < number) and number <= high):
        raise ChickenInputError(f"{name} must be a number in {span}, got {shown(value)}")
    return number
