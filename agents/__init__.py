"""PPO agents (stable-baselines3) for BAUVDive-v0 and BAUVYaw-v0. Needs the `rl` extra."""
