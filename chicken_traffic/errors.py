"""The package's one exception type for bad input, and how its messages show a value.

The checks that raise it live in :mod:`chicken_traffic.settings`."""

from __future__ import annotations

from typing import Any


class ChickenInputError(ValueError):
    """A parameter or an input is outside what the model allows; the message names it."""


def shown(value: Any, limit: int = 40) -> str:
    """``repr(value)`` cut to ``limit`` characters, so that ``10**400`` does not fill the error line."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 3]}..."
