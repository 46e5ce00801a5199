"""baselines.tuned against the generated module it was before the designs became data (tests/data/tuned_before.py,
a verbatim copy): every design, validation entry, run record and row controller is the same, value, type and order."""

from __future__ import annotations

import os
import runpy

import pytest

import baselines.tuned as tuned

BEFORE = runpy.run_path(os.path.join(os.path.dirname(__file__), "data", "tuned_before.py"))
NAMES = ("ROW_CONTROLLER", "RUNS", "TUNED", "VALIDATION", "SOURCE")


def _typed(value):
    """`value` with the type of every part spelled out: 0 and 0.0, a tuple and a list differ."""
    if isinstance(value, dict):
        return ("dict", [(_typed(k), _typed(v)) for k, v in value.items()])  # in order
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, [_typed(v) for v in value])
    return (type(value).__name__, repr(value))


@pytest.mark.parametrize("name", NAMES)
def test_the_same_values_as_the_generated_module(name):
    assert _typed(getattr(tuned, name)) == _typed(BEFORE[name])


def test_every_lookup_as_before():
    for key in BEFORE["TUNED"]:
        assert tuned.tuned_design(*key) == BEFORE["tuned_design"](*key)
    with pytest.raises(KeyError) as err:
        tuned.tuned_design("servo k=9", "dive", "nominal")
    with pytest.raises(KeyError) as before:
        BEFORE["tuned_design"]("servo k=9", "dive", "nominal")
    assert err.value.args == before.value.args


def test_the_designs_ship_as_package_data():
    import tomllib

    with open(os.path.join(os.path.dirname(os.path.dirname(__file__)), "pyproject.toml"), "rb") as fh:
        package_data = tomllib.load(fh)["tool"]["setuptools"]["package-data"]
    assert os.path.basename(tuned.DESIGNS_PATH) in package_data["baselines"]
    assert os.path.dirname(tuned.DESIGNS_PATH) == os.path.dirname(tuned.__file__)  # read beside the module, installed or not
