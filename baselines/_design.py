"""Validation of controller design arguments (shared by the thesis baselines)."""

from __future__ import annotations

import math
from typing import Any, Mapping


def check_design_keys(controller: str, given: Mapping[str, Any], allowed: Mapping[str, str]) -> None:
    """ValueError naming any unknown design argument and listing the valid ones."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        valid = ", ".join(f"{key} ({meaning})" for key, meaning in allowed.items())
        raise ValueError(f"unknown design argument(s) {unknown} for controller {controller!r}; valid: {valid}")


def positive_float(name: str, value: Any, upper: float = math.inf) -> float:
    """A finite float in (0, upper); ValueError naming the argument and the range otherwise."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not valid; it must be a number in (0, {upper})") from None
    if not (math.isfinite(out) and 0.0 < out < upper):
        raise ValueError(f"{name}={value!r} is not valid; it must be a finite number in (0, {upper})")
    return out


def non_negative_int(name: str, value: Any, upper: int) -> int:
    """An integer in [0, upper]; booleans and non-integral floats are refused."""
    integral = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and int(value) == value
    if not integral or not 0 <= value <= upper:
        raise ValueError(f"{name}={value!r} is not valid; it must be an integer in [0, {upper}]")
    return int(value)
