"""Train stock PPO on BAUVDiveRL-v0 for about a minute, then score it on the raw env with the project's evaluator.

Needs the `rl` extra. The model sees the RL view (scaled features, action repeat); agents.load_policy replays that view on the
raw env, so the score is the raw env's return, seeds and draws, as for every baseline in `make benchmark`.
"""

import argparse
import os

from stable_baselines3 import PPO

import bauv_gym  # noqa: F401  (registers the ids)
from agents import load_policy
from agents.loader import TrainedEnv, make_eval_env
from bauv_gym.evaluation import episode_metrics, run_episode
from bauv_gym.sb3 import make_vec_env

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=int, default=8192, help="agent steps; 8192 = one stock rollout and update, about a minute")
    parser.add_argument("--episodes", type=int, default=3, help="evaluation episodes (seeds 1000, 1001, ...)")
    parser.add_argument("--out", default="runs/example-ppo", help="folder for model.zip")
    args = parser.parse_args()
    n_envs = 4
    n_steps = min(2048, max(64, args.timesteps // n_envs))  # stock 2048, shorter only so a tiny budget ends one rollout
    model = PPO("MlpPolicy", make_vec_env("BAUVDiveRL-v0", n_envs=n_envs, seed=0), n_steps=n_steps, seed=0)
    model.learn(args.timesteps)
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "model.zip")
    model.save(path)
    trained = TrainedEnv("BAUVDiveRL-v0")  # a bare zip: say which id it was trained on
    env, _ = make_eval_env(trained)  # the raw env under the id
    policy = load_policy(path, env, record=trained)
    for seed in range(1000, 1000 + args.episodes):
        m = episode_metrics(run_episode(env, policy, seed=seed), "dive", env.control_period, env.episode_duration)
        print(f"seed {seed}: return {m['return']:.2f}, steady RMS error {m['rms_error_steady']:.4g} m, failed {bool(m['failed'])}")
    print(f"saved {path}")
