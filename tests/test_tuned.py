"""baselines/tuned.py (written by benchmarks.tune_classical): every tuned design builds a stabilising
controller on its plane at both benchmark fin frequencies, on its track's env, and keeps its row's k."""

import gymnasium as gym
import pytest

import bauv_gym  # noqa: F401
from baselines import controller_class, make_controller
from baselines.tuned import ROW_CONTROLLER, TUNED, VALIDATION, tuned_design
from benchmarks import splits


@pytest.mark.parametrize("key", sorted(TUNED), ids=lambda key: "-".join(key))
def test_tuned_design_builds_on_its_track(key):
    row, plane, track = key
    for f in splits.FIN_FREQUENCIES:
        observation = controller_class(ROW_CONTROLLER[row]).observation_mode
        env = gym.make(splits.PLANES[plane], fin_frequency=f, observation=observation, **splits.TRACK_KWARGS[track])
        controller = make_controller(ROW_CONTROLLER[row], env, **tuned_design(row, plane, track))
        if row.startswith("servo"):
            assert controller.k == int(row[-1])
    assert VALIDATION[key]["episodes"] > 0 and VALIDATION[key]["spent"] >= VALIDATION[key]["episodes"]


def test_unknown_row_names_what_is_tuned():
    with pytest.raises(KeyError, match="no tuned design"):
        tuned_design("servo k=9", "dive", "nominal")
