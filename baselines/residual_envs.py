"""The residual RL ids' base controller: servo k = 0 (baselines/servo.py) of a named or given design.

bauv_gym.residual takes its base controller as a factory and knows no controller; the residual ids
(bauv_gym/registration.py) name `make_residual_env` here as their entry point, a string gymnasium
imports on make, so `import bauv_gym` imports nothing of this package.

Base designs (`base_design`): ``"thesis"`` (k = 0 with the thesis weights: on the nominal and
held-out tracks it never fails), ``"tuned-nominal"`` / ``"tuned-realistic"`` (the validation-tuned
k = 0 rows of baselines/tuned.py), or a dict of servo design arguments (k = 0 unless it names k).
The realistic ids use ``"tuned-realistic"``: the thesis weights fail 93 % of the realistic dive
episodes (the rate-limited actuator cannot follow their fin-frequency swing), the tuned design 1 %.
The nominal ids use ``"thesis"``.
"""

from __future__ import annotations

from typing import Any

from bauv_gym.residual import ResidualConfig, ResidualEntryPoint
from bauv_gym.residual import residual_defaults as _residual_defaults

from . import make_controller
from .tuned import tuned_design

BASE_DESIGNS = ("thesis", "tuned-nominal", "tuned-realistic")


def base_design_arguments(base_design: Any, plane: str) -> dict[str, Any]:
    """The servo design arguments of a `base_design` (module docstring); ValueError for another name."""
    if isinstance(base_design, dict):
        return {"k": 0, **base_design}  # servo k = 0 unless the dict says otherwise
    if base_design not in BASE_DESIGNS:
        raise ValueError(f"base_design={base_design!r} is not valid; choose one of {BASE_DESIGNS} or a dict of "
                         "servo design arguments")
    if base_design == "thesis":
        return {"k": 0}  # servo k = 0 defaults to the thesis weights (baselines/servo.py)
    return tuned_design("servo k=0", plane, base_design.removeprefix("tuned-"))


def servo_base(env, base_design: Any):
    """The base controller (baselines.servo.ServoRegulator) of `base_design`, designed on the single raw env `env`."""
    return make_controller("servo", env, **base_design_arguments(base_design, env.spec_plane.name))


# entry point of the registered residual ids; their kwargs name the base design
make_residual_env = ResidualEntryPoint(base_factory=servo_base, base_design="thesis")


def residual_defaults(plane: str, base_design: Any = "thesis") -> ResidualConfig:
    """The settings of a residual id on `plane` with the servo base of `base_design`."""
    return _residual_defaults(plane, base_design, servo_base)
