"""agents.acceptance: stock SB3 on an RL id, then the nominal reached/failed fractions (tiny budget)."""

import json

import pytest

pytest.importorskip("stable_baselines3")

from agents import acceptance


@pytest.mark.slow
def test_stock_sac_tiny_run_writes_its_record(tmp_path, capsys):
    out = tmp_path / "sac"
    rc = acceptance.main(["--algo", "sac", "--env-id", "BAUVYawRL-v0", "--total-timesteps", "200", "--n-envs", "1",
                          "--episodes", "1", "--out", str(out)])
    assert rc == 0
    record = json.loads((out / "acceptance.json").read_text())
    assert record["args"]["algo"] == "sac" and record["timesteps"] == 200
    assert (out / "model.zip").stat().st_size > 0
    (episode,) = record["episodes"]
    assert episode["seed"] == 500 and record["failed"] == episode["failed"]
    assert "SAC defaults, 200 steps" in capsys.readouterr().out
    # the saved model loads back under the same algorithm and gives the same verdict
    assert acceptance.main(["--algo", "sac", "--env-id", "BAUVYawRL-v0", "--load", str(out / "model.zip"),
                            "--episodes", "1", "--out", str(out), "--force"]) == 0
    again = json.loads((out / "acceptance.json").read_text())
    assert again["episodes"][0]["return"] == pytest.approx(episode["return"], rel=1e-12)


def test_non_empty_out_needs_force(tmp_path):
    (tmp_path / "old.txt").write_text("a previous run")
    with pytest.raises(SystemExit) as exit_info:
        acceptance.main(["--algo", "sac", "--total-timesteps", "10", "--episodes", "1", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert (tmp_path / "old.txt").read_text() == "a previous run"


def test_env_kwargs_reach_training_and_the_evaluation_replay(tmp_path, monkeypatch):
    import bauv_gym.sb3

    made = []
    real = bauv_gym.sb3.make_vec_env
    monkeypatch.setattr(bauv_gym.sb3, "make_vec_env", lambda *a, **k: made.append(k) or real(*a, **k))
    out = tmp_path / "sac"
    assert acceptance.main(["--algo", "sac", "--env-id", "BAUVDiveRL-v0", "--env-kwargs", "repeat=16", "episode_duration=4.0",
                            "--total-timesteps", "64", "--n-envs", "1", "--episodes", "1", "--out", str(out)]) == 0
    assert made and made[0]["repeat"] == 16 and made[0]["episode_duration"] == 4.0
    record = json.loads((out / "acceptance.json").read_text())
    assert record["args"]["env_kwargs"] == [["repeat", 16], ["episode_duration", 4.0]]
    model = str(out / "model.zip")
    (as_trained, _), (as_default, _) = (acceptance.evaluate(model, "sac", "BAUVDiveRL-v0", 1, 500, kwargs, fin_uncertainty=0.0)
                                        for kwargs in ({"repeat": 16, "episode_duration": 4.0}, {"episode_duration": 4.0}))
    assert as_trained[0]["return"] == pytest.approx(record["episodes"][0]["return"], rel=1e-12)
    assert as_trained[0]["return"] != as_default[0]["return"]  # the replay holds each action for 16 steps, not 8


def test_env_kwargs_must_be_assignments():
    with pytest.raises(SystemExit) as exit_info:
        acceptance.main(["--env-kwargs", "repeat16", "--episodes", "1"])
    assert exit_info.value.code == 2
