"""baselines (the package): the controller registry (register_controller, controller_names, controller_class,
make_controller, _load_all) by hand; the expected names are the documented ones (README.md's lists), written out here, not
read back from the registry."""

from __future__ import annotations

import sys

import gymnasium as gym
import pytest

import baselines
from baselines import controller_class, controller_names, make_controller, register_controller
from baselines.base import Controller


CONTROLLERS = {  # name -> (module, class)
    "adaptive-dive": ("baselines.adaptive_dive", "AdaptiveDiveController"),
    "adaptive-yaw": ("baselines.adaptive_yaw", "AdaptiveYaw"),
    "mpc": ("baselines.mpc", "MPC"),
    "mpc-oracle": ("baselines.mpc", "MPCOracle"),
    "servo": ("baselines.servo", "ServoRegulator"),
    "zero": ("baselines.zero", "ZeroAction"),
}


def test_the_names_are_the_documented_controllers_sorted():
    assert controller_names() == ("adaptive-dive", "adaptive-yaw", "mpc", "mpc-oracle", "servo", "zero")
    for name, (module, cls) in CONTROLLERS.items():
        found = controller_class(name)
        assert (found.__module__, found.__name__, found.name) == (module, cls, name)


def test_an_unknown_name_is_refused_with_the_valid_ones():
    with pytest.raises(ValueError) as error:
        controller_class("pid")
    assert str(error.value) == ("unknown controller 'pid'; valid names are "
                                "('adaptive-dive', 'adaptive-yaw', 'mpc', 'mpc-oracle', 'servo', 'zero')")


def test_make_controller_builds_the_class_with_the_design_arguments():
    env = gym.make("BAUVDive-v0", observation="state")
    servo = make_controller("servo", env, k=0, r=2e-4)
    assert type(servo).__name__ == "ServoRegulator" and servo.design["k"] == 0 and servo.design["r"] == 2e-4
    assert type(make_controller("zero", gym.make("BAUVDive-v0"))).__name__ == "ZeroAction"


def test_register_controller_files_the_class_under_its_name_and_returns_it(monkeypatch):
    monkeypatch.setattr(baselines, "_REGISTRY", dict(baselines._REGISTRY))  # restored after the test

    class Probe(Controller):
        name, planes, observation_mode, observes = "probe-8b", ("dive",), "state", "nothing"

    assert register_controller(Probe) is Probe
    assert controller_class("probe-8b") is Probe and "probe-8b" in controller_names()
    assert baselines._REGISTRY["probe-8b"] is Probe


def test_load_all_imports_every_controller_module_but_base(monkeypatch):
    """From an empty registry and no controller module imported, the first `controller_names()` imports them all
    (each registers itself) and leaves `baselines.base` as it was (its classes keep their identity)."""
    monkeypatch.setattr(baselines, "_REGISTRY", {})
    base = sys.modules["baselines.base"]
    for key in [k for k in sys.modules if k.startswith("baselines.") and k != "baselines.base"]:
        attribute = key.split(".", 1)[1]
        if "." not in attribute and hasattr(baselines, attribute):
            monkeypatch.setattr(baselines, attribute, getattr(baselines, attribute))  # restored after the test
        monkeypatch.delitem(sys.modules, key)
    assert controller_names() == tuple(sorted(CONTROLLERS))
    assert sys.modules["baselines.base"] is base
    for module, _ in CONTROLLERS.values():
        assert module in sys.modules
