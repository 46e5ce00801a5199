"""Argument checks shared by the envs and the realism layer: one message format for every bad value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def checked_number(name: str, value: Any, low: float = -math.inf, high: float = math.inf, allow_inf: bool = False, unit: str = "") -> float:
    """`value` as a float in [low, high] (NaN, bools (NumPy's too), strings, non-numbers and, unless allowed, infinities
    refused: a quoted number is not converted, as the envs' own keyword checks refuse it).

    The ValueError names the argument, the value and the valid range.
    """
    number_kind = "a number" if allow_inf else "a finite number"
    if (low, high) == (-math.inf, math.inf):
        valid = number_kind
    elif high == math.inf:  # "[0.0, inf]" would read as if inf were accepted
        valid = f"{number_kind} >= {low}"
    elif low == -math.inf:
        valid = f"{number_kind} <= {high}"
    else:
        valid = f"a number in [{low}, {high}]"
    suffix = f" ({unit}{', inf = none' if allow_inf else ''})" if unit else ""
    shown = value.item() if isinstance(value, np.generic) else value  # 1.5, not numpy 2's np.float64(1.5)
    text = f"{name}={shown!r} is not valid; it must be {valid}{suffix}"
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(text)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(text) from None
    if math.isnan(number) or number < low or number > high or (math.isinf(number) and not allow_inf):
        raise ValueError(text)
    return number
