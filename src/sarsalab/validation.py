"""Parameter checks with messages that name the field and its allowed range."""

from __future__ import annotations

import math
from collections.abc import Iterable


class ConfigError(ValueError):
    """A parameter outside its allowed range, or an unknown name."""


def check_range(
    name: str,
    value: float,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` if it is a finite number within the given bounds, else raise."""
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    rng = f"{left}{lo_s}, {hi_s}{right}"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number in {rng}, got {value!r}") from None
    bad = (
        math.isnan(v)
        or (lo is not None and (v < lo or (lo_open and v == lo)))
        or (hi is not None and (v > hi or (hi_open and v == hi)))
    )
    if bad:
        raise ConfigError(f"{name} = {value!r} is out of range: allowed {rng}")
    return v


def check_int(name: str, value: int, lo: int = 0, hi: int | None = None) -> int:
    """Return ``value`` if it is an integer within ``[lo, hi]``, else raise."""
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            if float(value) != int(value):
                raise ValueError
            value = int(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be an integer, got {value!r}") from None
    if value < lo or (hi is not None and value > hi):
        raise ConfigError(
            f"{name} = {value} is out of range: allowed [{lo}, {'inf' if hi is None else hi}]"
        )
    return value


def check_choice(name: str, value: str, choices: Iterable[str], plural: str | None = None) -> str:
    """Return ``value`` if it is one of ``choices``, else raise listing them."""
    choices = list(choices)
    if value not in choices:
        raise ConfigError(
            f"unknown {name} {value!r}; valid {plural or name + 's'} are: {', '.join(choices)}"
        )
    return value
