"""Score your own policy (anything with reset() and act(obs)) with the project's evaluator: here a depth LQI."""

import argparse

import control
import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registers the ids)
from bauv_gym.evaluation import episode_metrics, run_episode
from bauv_gym.linearize import linear_model


class DepthLQI:
    def __init__(self, env, q_integral=10.0, r=1e-2):
        self.dt, self.state = env.unwrapped.control_period, env.unwrapped.observation_layout.state
        lin = linear_model(env.unwrapped.nominal_plant)  # the nominal plant only: x = (w, q, z, theta), input beta
        A = np.block([[lin.A, np.zeros((4, 1))], [lin.C[None, :], np.zeros((1, 1))]])  # the last state: integral of z - r
        zoh = control.c2d(control.ss(A, np.append(lin.B, 0.0)[:, None], np.eye(5), 0), self.dt)
        self.K = np.asarray(control.dlqr(zoh.A, zoh.B, np.diag([1.0, 1.0, 1.0, 1.0, q_integral]), r)[0]).ravel()

    def reset(self):
        self.integral = 0.0

    def act(self, obs):  # obs: y, r, y - r, sin and cos of the fin phase, then the plant state
        self.integral += float(obs[2]) * self.dt
        x = np.append(obs[self.state] - [0.0, 0.0, obs[1], 0.0], self.integral)  # regulate z - r, not z
        return np.array([-self.K @ x], dtype=np.float32)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--duration", type=float, default=60.0, help="episode length (s)")
    args = parser.parse_args()
    env = gym.make("BAUVDive-v0", observation="state", episode_duration=args.duration)
    for seed in range(args.episodes):
        m = episode_metrics(run_episode(env, DepthLQI(env), seed=seed), "dive", env.unwrapped.control_period, args.duration)
        print(f"seed {seed}: return {m['return']:.1f}, steady RMS error {m['rms_error_steady']:.4f} m, failed {bool(m['failed'])}")
