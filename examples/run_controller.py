"""Run one of the thesis's controllers on a raw env and score each episode with the project's evaluator."""

import argparse

import gymnasium as gym

import bauv_gym  # noqa: F401  (registers the ids)
from baselines import controller_class, controller_names, make_controller
from bauv_gym.evaluation import episode_metrics, run_episode

ENV_IDS = {"dive": "BAUVDive-v0", "yaw": "BAUVYaw-v0"}

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--controller", choices=controller_names(), default="servo")
    parser.add_argument("--plane", choices=sorted(ENV_IDS), default="dive")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--duration", type=float, default=60.0, help="episode length (s)")
    args = parser.parse_args()
    # A controller is designed for one observation mode ("output": y, r, y - r, fin phase; "state": + the plant state).
    mode = controller_class(args.controller).observation_mode
    env = gym.make(ENV_IDS[args.plane], observation=mode, episode_duration=args.duration)
    controller = make_controller(args.controller, env)  # designed from the env's nominal parameters only
    base = env.unwrapped
    for seed in range(args.episodes):
        traj = run_episode(env, controller, seed=seed)
        m = episode_metrics(traj, args.plane, base.control_period, base.episode_duration)
        print(f"{args.controller} seed {seed}: target {traj.target:+.3f}, return {m['return']:.2f}, "
              f"steady RMS error {m['rms_error_steady']:.4g}, failed {bool(m['failed'])}")
