"""agents.realistic: nominal and realistic vehicles in one VecEnv, the frame stack and its replay at evaluation."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

SHORT = {"episode_duration": 2.0}  # 32 agent steps an episode
REAL = "BAUVDiveRealisticRL-v0"


def _actions(n_envs: int, steps: int) -> np.ndarray:
    return np.random.default_rng(1).uniform(-1, 1, (steps, n_envs, 1)).astype(np.float32)



def _predicted_angles(model, venv, bias_limit: float) -> list[float]:
    """The bias angles model.predict commands over one episode of the (stacked) training VecEnv."""
    obs, betas = venv.reset(), []
    while True:
        action = model.predict(obs, deterministic=True)[0]
        betas.append(float(np.clip(action[0, 0], -1, 1)) * bias_limit)
        obs, _, done, _ = venv.step(action)
        if done[0]:
            return betas

def test_mixed_vec_env_is_its_parts_side_by_side_seeded_as_one():
    """Vehicle i of the mix (seed s) = vehicle i of its part seeded s + (its offset), step for step,
    through the autoresets: the first round(share n) vehicles nominal, the rest realistic."""
    from agents.realistic import training_env
    from bauv_gym.sb3 import BAUVVecEnv

    kwargs = {"observe_applied": False, **SHORT}
    mixed = training_env(REAL, 4, 11, kwargs, nominal_share=0.25).venv  # under VecMonitor
    nominal = BAUVVecEnv("BAUVDiveRL-v0", num_envs=1, seed=11, **SHORT)
    realistic = BAUVVecEnv(REAL, num_envs=3, seed=12, **kwargs)
    np.testing.assert_array_equal(mixed.reset(), np.concatenate([nominal.reset(), realistic.reset()]))
    dones_seen = 0
    for a in _actions(4, 40):
        obs, rew, done, infos = mixed.step(a)
        o1, r1, d1, i1 = nominal.step(a[:1])
        o2, r2, d2, i2 = realistic.step(a[1:])
        np.testing.assert_array_equal(obs, np.concatenate([o1, o2]))
        np.testing.assert_array_equal(rew, np.concatenate([r1, r2]))
        np.testing.assert_array_equal(done, np.concatenate([d1, d2]))
        for i in np.flatnonzero(done):
            np.testing.assert_array_equal(infos[i]["terminal_observation"], (i1 + i2)[i]["terminal_observation"])
        dones_seen += int(done.sum())
    assert dones_seen >= 4  # every vehicle ended an episode at least once (timeout or envelope)
    assert [c.observe_applied for c in mixed.get_attr("config")] == [False] * 4  # each vehicle's part answers
    assert [p.env_id for p in mixed.parts] == ["BAUVDiveRL-v0", REAL]


@pytest.mark.parametrize("kwargs, message", [
    ({"env_id": "BAUVDiveRL-v0", "env_kwargs": {"observe_applied": False}, "nominal_share": 0.5}, "realistic RL id"),
    ({"env_id": REAL, "env_kwargs": {}, "nominal_share": 0.5}, "observe_applied=False"),
    ({"env_id": REAL, "env_kwargs": {"observe_applied": False}, "nominal_share": 0.05}, "gives 0 nominal vehicles"),
    ({"env_id": REAL, "env_kwargs": {}, "nominal_share": 1.0}, r"\[0, 1\)"),
    ({"env_id": REAL, "env_kwargs": {}, "n_stack": 0}, r"n_stack=0"),
    ({"env_id": REAL, "env_kwargs": {}, "fin_frequencies": (6.0, 7.0, 8.0)}, "3 equal fin-frequency groups"),
    ({"env_id": REAL, "env_kwargs": {"fin_frequency": 6.0}, "fin_frequencies": (6.0, 8.0)}, "not both"),
])
def test_bad_mix_settings_are_value_errors_naming_them(kwargs, message):
    from agents.realistic import check_mix

    args = {"n_envs": 4, "n_stack": 1, "nominal_share": 0.0, "fin_frequencies": (), **kwargs}
    with pytest.raises(ValueError, match=message):
        check_mix(args["env_id"], args["env_kwargs"], args["nominal_share"], args["n_envs"], args["n_stack"], args["fin_frequencies"])


def test_the_mix_over_fin_frequencies_puts_each_group_on_its_frequency():
    """fin_frequencies (6, 8) with a quarter nominal: per frequency its nominal vehicles, then its realistic ones."""
    from agents.realistic import parts, training_env

    kwargs = {"observe_applied": False, **SHORT}
    assert [(i, n, kw.get("fin_frequency")) for i, n, kw in parts(REAL, 8, kwargs, 0.25, (6.0, 8.0))] == [
        ("BAUVDiveRL-v0", 1, 6.0), (REAL, 3, 6.0), ("BAUVDiveRL-v0", 1, 8.0), (REAL, 3, 8.0)]
    venv = training_env(REAL, 8, 0, kwargs, 0.25, 1, (6.0, 8.0)).venv
    assert [p.vector_env.template.fin_frequency for p in venv.parts] == [6.0, 6.0, 8.0, 8.0]


def test_frame_stack_equals_sb3s_vec_frame_stack_through_resets():
    """FrameStack on the unstacked observations = VecFrameStack's, including the zeros after an autoreset."""
    from stable_baselines3.common.vec_env import VecFrameStack

    from agents.realistic import FrameStack
    from bauv_gym.sb3 import BAUVVecEnv

    stacked = VecFrameStack(BAUVVecEnv(REAL, num_envs=2, seed=5, **SHORT), 3)
    plain = BAUVVecEnv(REAL, num_envs=2, seed=5, **SHORT)
    frames = [FrameStack(3), FrameStack(3)]
    first = plain.reset()
    np.testing.assert_array_equal(stacked.reset(), np.stack([f.push(first[i]) for i, f in enumerate(frames)]))
    resets = 0
    for a in _actions(2, 45):
        s_obs, _, done, _ = stacked.step(a)
        p_obs, _, p_done, _ = plain.step(a)
        for i, f in enumerate(frames):
            if p_done[i]:
                f.reset()
                resets += 1
        np.testing.assert_array_equal(s_obs, np.stack([f.push(p_obs[i]) for i, f in enumerate(frames)]))
    assert resets >= 2


def test_a_mixed_stacked_trial_evaluates_as_it_trained(tmp_path):
    """agents.trial with nominal_share and n_stack records n_stack; agents.load_policy on the raw env gives the
    return of the stacked RL id under model.predict (actor="sb3"), and its float64 actor (benchmarks.compare's
    batched one) the same actions alone and in a batch; on the nominal raw env too (no applied angle)."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from agents.realistic import training_env
    from agents import load_policy
    from agents.loader import make_eval_env, trained_env
    from agents.trial import TrialSpec, run_trial
    from bauv_gym.evaluation import run_episode, run_episodes

    kwargs = {"observe_applied": False, **SHORT}
    spec = TrialSpec(env_id=REAL, seed=2, total_timesteps=64, n_envs=4, env_kwargs=kwargs, eval_episodes=1,
                     hyperparams={"n_steps": 16, "batch_size": 32, "n_epochs": 1}, n_stack=3, nominal_share=0.25)
    run_trial(spec, str(tmp_path))
    path = str(tmp_path / "model.zip")
    trained = trained_env(path)
    assert trained.n_stack == 3 and trained.env_kwargs == kwargs
    model = PPO.load(path, device="cpu")
    raw, config = make_eval_env(trained)
    policy = load_policy(path, raw, actor="sb3")
    betas = _predicted_angles(model, training_env(REAL, 1, 7, kwargs, 0.0, 3), config.bias_limit)
    traj = run_episode(raw, policy, seed=7)
    np.testing.assert_allclose(traj.beta[1::config.repeat][:len(betas)], betas, atol=1e-6)  # one decision every repeat steps
    assert len(betas) == -(-(len(traj.t) - 1) // config.repeat)
    batched = load_policy(path, raw, actor="numpy")
    alone = run_episode(raw, batched, seed=7)
    np.testing.assert_allclose(alone.beta, traj.beta, atol=1e-6)
    both = run_episodes(gym.make_vec("BAUVDiveRealistic-v0", num_envs=2, observation="state", **SHORT), batched.batch(2), [7, 8])
    np.testing.assert_array_equal(both[0].beta, alone.beta)
    nominal = gym.make("BAUVDive-v0", observation="state", **SHORT)
    assert np.isfinite(run_episode(nominal, load_policy(path, nominal), seed=7).episode_return)


def test_a_model_that_observes_the_applied_angle_refuses_the_ideal_actuator(tmp_path):
    """agents.load_policy of a realistic-id model (applied angle observed) on the nominal env: a ValueError,
    not a silently wrong feature."""
    import gymnasium as gym

    from agents import load_policy
    from agents.trial import TrialSpec, run_trial

    spec = TrialSpec(env_id=REAL, seed=0, total_timesteps=16, n_envs=1, env_kwargs=dict(SHORT), eval_episodes=1,
                     hyperparams={"n_steps": 16, "batch_size": 16, "n_epochs": 1})
    run_trial(spec, str(tmp_path))
    with pytest.raises(ValueError, match="applied angle"):
        load_policy(str(tmp_path / "model.zip"), gym.make("BAUVDive-v0", observation="state", **SHORT))


def test_a_trial_continues_a_shipped_nominal_model_on_the_mix(tmp_path):
    """--init-model with {seed}: the trial starts from that seed's weights (before any update they act
    alike), with the trial's own settings on top; a missing seed's model is an error naming it."""
    import torch
    from stable_baselines3 import PPO

    from agents.trial import TrialSpec, check_spec, init_model_path, run_trial

    init = "agents/models/dive-rl/seeds/seed{seed}/model.zip"
    spec = TrialSpec(env_id=REAL, seed=1, total_timesteps=16, n_envs=4, env_kwargs={"observe_applied": False, **SHORT},
                     eval_episodes=1, hyperparams={"n_steps": 4, "batch_size": 16, "n_epochs": 1, "learning_rate": 0.0},
                     nominal_share=0.25, init_model=init)
    run_trial(spec, str(tmp_path))
    start, after = PPO.load(init_model_path(spec), device="cpu"), PPO.load(str(tmp_path / "model.zip"), device="cpu")
    assert after.n_steps == 4 and after.gamma == start.gamma
    for a, b in zip(start.policy.parameters(), after.policy.parameters()):  # learning rate 0: the weights as loaded
        assert torch.equal(a, b)
    with pytest.raises(ValueError, match="seed 99"):
        check_spec(TrialSpec(env_id=REAL, seed=99, env_kwargs={"observe_applied": False}, init_model=init))


def test_validate_names_bad_rows_and_folders_and_brackets_the_mean(tmp_path):
    """agents.validate: an unknown classical row and a folder without seeds are ValueErrors naming them;
    the bootstrap interval of a mean holds the mean and shrinks to it for equal values."""
    from agents.validate import bootstrap_mean, classical_maker, seed_folders

    with pytest.raises(ValueError, match="'servo k=9'"):
        classical_maker("servo k=9", "dive", "realistic")
    with pytest.raises(ValueError, match="no seed<k>/model.zip"):
        seed_folders(str(tmp_path))
    mean, low, high = bootstrap_mean([1.0, 2.0, 3.0, 10.0])
    assert low <= mean <= high and mean == 4.0 and high - low > 1.0
    assert bootstrap_mean([2.0] * 5) == (2.0, 2.0, 2.0)


def test_a_sac_trial_on_the_stacked_mix_over_fin_frequencies_trains_and_replays(tmp_path):
    """agents.trial with algo sac on the realistic yaw mix (a quarter nominal per fin frequency, 6 and 8
    Hz, frame stack 4): the replay buffer holds all 8 vehicles, SAC does `gradient_steps` updates per
    vector step once past learning_starts (so per sample: gradient_steps / n_envs), and the saved
    model runs on the raw realistic and nominal envs under agents.load_policy (float64 actor), acting as model.predict on the
    stacked RL id."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    from agents.realistic import training_env
    from agents import load_policy
    from agents.loader import make_eval_env, trained_env
    from agents.trial import TrialSpec, run_trial
    from bauv_gym.evaluation import run_episode

    real = "BAUVYawRealisticRL-v0"
    kwargs = {"observe_applied": False, **SHORT}
    spec = TrialSpec(env_id=real, algo="sac", seed=3, total_timesteps=64, n_envs=8, env_kwargs=kwargs, eval_episodes=1,
                     hyperparams={"learning_starts": 16, "batch_size": 16, "gradient_steps": 2}, n_stack=4,
                     nominal_share=0.25, fin_frequencies=(6.0, 8.0))
    summary = run_trial(spec, str(tmp_path))
    assert summary["timesteps"] == 64 and np.isfinite(summary["return"])
    path = str(tmp_path / "model.zip")
    trained = trained_env(path)
    assert trained.algo == "sac" and trained.n_stack == 4
    model = SAC.load(path, device="cpu")
    # vector steps at 8, 16, ..., 64 samples; those past learning_starts=16 (6 of them) train twice each
    assert model._n_updates == 2 * (64 // 8 - 16 // 8)
    raw, config = make_eval_env(trained)
    betas = _predicted_angles(model, training_env(real, 1, 7, kwargs, 0.0, 4), config.bias_limit)
    traj = run_episode(raw, load_policy(path, raw, actor="numpy"), seed=7)
    np.testing.assert_allclose(traj.beta[1::config.repeat][:len(betas)], betas, atol=1e-6)
    nominal = gym.make("BAUVYaw-v0", observation="state", **SHORT)
    assert np.isfinite(run_episode(nominal, load_policy(path, nominal), seed=7).episode_return)
