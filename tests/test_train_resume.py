"""agents.train --resume: the step count, evaluation history and reward statistics go on (issue 12, defect 9)."""

import json
import pickle
import shutil

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

TINY = ["--env-id", "BAUVDive-v0", "--n-envs", "2", "--n-steps", "128", "--batch-size", "64", "--n-epochs", "1",
        "--eval-freq", "256", "--n-eval-episodes", "1", "--checkpoint-freq", "256", "--episode-duration", "1.0",
        "--subproc", "false", "--progress-bar", "false"]
N = 512  # two rollouts of 2 x 128 steps; an evaluation and a checkpoint after each


def _evaluations(run):
    return np.load(run / "runs" / "evaluations.npz")


def _return_count(run, steps):
    with open(run / "runs" / "checkpoints" / f"ppo_vecnormalize_{steps}_steps.pkl", "rb") as fh:
        return float(pickle.load(fh).ret_rms.count)


@pytest.fixture(scope="module")
def first_part(tmp_path_factory):
    from agents.train import main

    run = tmp_path_factory.mktemp("resume") / "run"
    main(TINY + ["--total-timesteps", str(N), "--out", str(run)])
    return run


@pytest.fixture()
def run(first_part, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(first_part, copy)
    return copy


def test_resume_continues_steps_evaluations_and_statistics(run):
    from stable_baselines3 import PPO

    from agents.train import main

    before = _evaluations(run)
    assert before["timesteps"].tolist() == [256, 512]
    main(["--resume", str(run), "--total-timesteps", str(2 * N)])

    assert PPO.load(run / "model.zip", device="cpu").num_timesteps == 2 * N
    record = json.loads((run / "train.json").read_text())
    assert record["timesteps"] == 2 * N and record["resumed_from"]["timesteps"] == N
    assert record["args"]["total_timesteps"] == 2 * N and record["args"]["n_steps"] == 128  # the run's settings
    after = _evaluations(run)
    assert after["timesteps"].tolist() == [256, 512, 768, 1024]  # both parts, in order, the same schedule
    np.testing.assert_array_equal(after["results"][:2], before["results"])
    assert record["eval_curve"]["timesteps"] == [256, 512, 768, 1024]
    # one return per env per step: a continued count reaches 2N, a reset one would restart from 0
    assert _return_count(run, N) == pytest.approx(N, abs=1)
    assert _return_count(run, 2 * N) == pytest.approx(2 * N, abs=1)


def test_resume_after_an_interruption_drops_evaluations_past_the_checkpoint(run):
    """Killed after the evaluation at 512 but before its checkpoint: resume from 256, re-evaluate 512."""
    from agents.train import main

    for name in ("ppo_512_steps.zip", "ppo_vecnormalize_512_steps.pkl"):
        (run / "runs" / "checkpoints" / name).unlink()
    (run / "train.json").unlink()  # an interrupted run has only runs/args.json
    main(["--resume", str(run)])  # to the recorded total
    record = json.loads((run / "train.json").read_text())
    assert record["timesteps"] == N and record["resumed_from"]["timesteps"] == 256
    assert _evaluations(run)["timesteps"].tolist() == [256, 512]
    assert _return_count(run, N) == pytest.approx(N, abs=1)


def _error(capsys, argv):
    from agents.train import parse_args

    with pytest.raises(SystemExit) as exc:
        parse_args(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


def test_resume_errors_are_argument_errors(run, tmp_path, capsys):
    err = _error(capsys, ["--resume", str(run)])
    assert f"finished at {N} steps" in err  # nothing left to train
    err = _error(capsys, ["--resume", str(run), "--total-timesteps", "256"])
    assert "below the run's recorded 512" in err
    err = _error(capsys, ["--resume", str(run), "--total-timesteps", "1024", "--gamma", "0.9"])
    assert "--gamma cannot be given" in err
    err = _error(capsys, ["--resume", str(tmp_path / "nosuch")])
    assert "no such run folder" in err

    shutil.move(run / "runs" / "checkpoints", tmp_path / "run_checkpoints")
    err = _error(capsys, ["--resume", str(run), "--total-timesteps", "1024"])
    assert "no checkpoint" in err and str(run) in err

    bare = tmp_path / "bare"
    bare.mkdir()
    err = _error(capsys, ["--resume", str(bare)])
    assert "no checkpoint" in err and str(bare) in err

    (run / "runs" / "args.json").unlink()
    (run / "train.json").unlink()
    shutil.copytree(tmp_path / "run_checkpoints", run / "runs" / "checkpoints")
    assert "no run record" in _error(capsys, ["--resume", str(run), "--total-timesteps", "1024"])


def test_resume_needs_the_statistics_beside_the_checkpoint(run, capsys):
    (run / "runs" / "checkpoints" / f"ppo_vecnormalize_{N}_steps.pkl").unlink()
    err = _error(capsys, ["--resume", str(run), "--total-timesteps", "1024"])
    assert "no VecNormalize statistics" in err and f"ppo_{N}_steps.zip" in err
