"""baselines.tuned (baselines/tuned_designs.json, written by benchmarks.tune_classical): every tuned design builds a stabilising
controller on its plane at both benchmark fin frequencies, on its track's env, and keeps its row's k."""

import gymnasium as gym
import pytest

import bauv_gym  # noqa: F401
from baselines import controller_class, make_controller
from baselines.tuned import ROW_CONTROLLER, TUNED, VALIDATION, tuned_design
from agents import splits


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


def test_the_mpc_tuned_row_is_what_the_benchmark_builds():
    from agents import policy_table, tracks
    from benchmarks import compare

    assert {(p, t) for (r, p, t) in TUNED if r == "mpc"} == {(p, t) for p in splits.PLANES for t in splits.TRACK_KWARGS}
    spec = policy_table.PolicySpec("mpc tuned", "mpc", tuned_row="mpc")
    cases = [c for c in tracks.nominal_cases(1, (8.0,)) if c.name == "scale 1.0"] + tracks.realistic_cases(1)
    for case in cases:
        design = TUNED[("mpc", tracks.PLANE[case.env_id], policy_table.TUNED_FOR[case.track])]
        assert policy_table.design_of(spec, case) == design
        env = gym.make(case.env_id, fin_frequency=case.fin_frequency, observation="state", **dict(case.env_kwargs))
        built = compare.make_policy(spec, env, case, "agents/models")
        assert built.name == "mpc"
        for name, value in design.items():
            assert getattr(built, name) == value, (case.track, case.env_id, name)
