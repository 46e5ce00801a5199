"""bauv_gym.validation.checked_number: every range form of its message, and what it accepts or refuses.

Each expected message is written out in full from the documented format
``{name}={value!r} is not valid; it must be {valid}{suffix}``, not read back from the code.
"""

import math
import re

import pytest

from bauv_gym.validation import checked_number


def refuses(message, *args, **kwargs):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        checked_number(*args, **kwargs)


def test_unbounded_refuses_inf_by_default_and_says_finite():
    # no range given: (-inf, inf); allow_inf defaults to False, so inf is refused and the text says "finite"
    refuses("x=inf is not valid; it must be a finite number", "x", math.inf)
    refuses("x=-inf is not valid; it must be a finite number", "x", -math.inf)
    assert checked_number("x", -3) == -3.0


def test_unbounded_with_inf_allowed_says_a_number():
    assert checked_number("x", math.inf, allow_inf=True) == math.inf
    refuses("x=nan is not valid; it must be a number", "x", math.nan, allow_inf=True)


def test_half_open_ranges_read_as_inequalities():
    # high = inf: ">= low"; low = -inf: "<= high"
    refuses("a=-1 is not valid; it must be a finite number >= 0.0", "a", -1, 0.0)
    refuses("b=3 is not valid; it must be a finite number <= 2.0", "b", 3, high=2.0)
    refuses("b=inf is not valid; it must be a number <= 2.0", "b", math.inf, high=2.0, allow_inf=True)
    assert checked_number("b", -math.inf, high=2.0, allow_inf=True) == -math.inf
    assert checked_number("b", 2, high=2.0) == 2.0  # the bound itself is inside


def test_closed_range_and_its_bounds():
    refuses("c=1.5 is not valid; it must be a number in [0.0, 1.0]", "c", 1.5, 0.0, 1.0)
    refuses("c=-0.5 is not valid; it must be a number in [0.0, 1.0]", "c", -0.5, 0.0, 1.0)
    assert checked_number("c", 0, 0.0, 1.0) == 0.0 and checked_number("c", 1, 0.0, 1.0) == 1.0


def test_unit_suffix_and_its_inf_note():
    # the suffix is " (unit)" and, when inf is allowed, " (unit, inf = none)"; no unit: no suffix at all
    refuses("d=-2.0 is not valid; it must be a finite number >= 0.0 (s)", "d", -2.0, 0.0, unit="s")
    refuses("d=-2.0 is not valid; it must be a number >= 0.0 (s, inf = none)", "d", -2.0, 0.0, allow_inf=True, unit="s")
    assert checked_number("d", math.inf, 0.0, allow_inf=True, unit="s") == math.inf


def test_bools_and_non_numbers_get_the_same_message():
    refuses("e=True is not valid; it must be a finite number", "e", True)
    refuses("e='fast' is not valid; it must be a finite number", "e", "fast")
    refuses("e=None is not valid; it must be a finite number", "e", None)
    refuses("e='2.5' is not valid; it must be a finite number", "e", "2.5")  # a quoted number is not converted


def test_numpy_bools_are_refused_and_numpy_scalars_print_as_plain_numbers():
    import numpy as np

    refuses("e=True is not valid; it must be a finite number", "e", np.True_)
    refuses("e=False is not valid; it must be a number in [-1.0, 1.0]", "e", np.False_, -1.0, 1.0)
    refuses("e=1.5 is not valid; it must be a number in [0.0, 1.0]", "e", np.float64(1.5), 0.0, 1.0)
    refuses("e=nan is not valid; it must be a finite number", "e", np.float32("nan"))
    assert checked_number("e", np.float32(0.5), 0.0, 1.0) == 0.5
