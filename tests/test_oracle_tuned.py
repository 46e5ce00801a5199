"""baselines.tuned's look-up (mutation run 7): the design it returns and the error naming what is tuned."""

from __future__ import annotations

import pytest

from baselines.tuned import TUNED, tuned_design


def test_a_tuned_design_is_a_copy_of_its_entry():
    key = ("servo k=0", "dive", "nominal")
    design = tuned_design(*key)
    assert design == TUNED[key] and design is not TUNED[key]
    design["r"] = -1.0  # a caller changing its design does not change the table
    assert TUNED[key]["r"] != -1.0 and tuned_design(*key)["r"] == TUNED[key]["r"]
    assert tuned_design("adaptive-dive", "dive", "nominal") == {}  # the package default won there


@pytest.mark.parametrize("key", [("servo k=9", "dive", "nominal"), ("mpc", "dive", "thesis"), ("adaptive-yaw", "dive", "nominal")])
def test_an_untuned_key_names_itself_and_every_tuned_key(key):
    with pytest.raises(KeyError) as err:
        tuned_design(*key)
    assert err.value.args == (f"no tuned design for {key!r}; tuned: {sorted(TUNED)!r}",)
