"""The package's one exception type for bad input, and the one check every settings dict passes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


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
