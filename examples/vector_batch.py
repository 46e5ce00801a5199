"""Step a batch of vehicles at once: gym.make_vec gives the native vector env (every vehicle in one set of arrays)."""

import argparse
import time

import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registers the ids)
from baselines import make_controller

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=2000, help="control steps of the whole batch")
    parser.add_argument("--duration", type=float, default=10.0, help="episode length (s)")
    args = parser.parse_args()
    settings = {"observation": "state", "episode_duration": args.duration}
    venv = gym.make_vec("BAUVDive-v0", num_envs=args.num_envs, **settings)
    servo = make_controller("servo", gym.make("BAUVDive-v0", **settings))  # designed on one env, acts on the batch
    obs, _ = venv.reset(seed=0)
    print(f"observations {obs.shape}, actions {venv.action_space.shape}")
    starts, resetting = np.ones(args.num_envs, dtype=bool), np.zeros(args.num_envs, dtype=bool)
    ended = failed = 0
    start = time.perf_counter()
    for _ in range(args.steps):
        actions, _ = servo.predict(obs, episode_start=starts)
        obs, reward, terminated, truncated, info = venv.step(actions)
        ended, failed = ended + int(np.sum(terminated | truncated)), failed + int(np.sum(terminated))
        # Autoreset on the next step: that step ignores the action and returns the new episode's first observation,
        # so the controller's copy for that vehicle restarts one step later.
        starts, resetting = resetting, terminated | truncated
    elapsed = time.perf_counter() - start
    print(f"{args.num_envs} vehicles x {args.steps} steps in {elapsed:.2f} s: {args.num_envs * args.steps / elapsed:.0f} vehicle-steps/s")
    print(f"episodes ended {ended}, failed {failed}, median |tracking error| now {np.median(np.abs(info['tracking_error'])):.4f} m")
