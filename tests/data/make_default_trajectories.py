"""Write tests/data/default_trajectories.npz from the env as it is on main (before the realism layer)."""
import gymnasium as gym, numpy as np, bauv_gym
out = {}
for env_id in ("BAUVDive-v0", "BAUVYaw-v0"):
    for obs_mode in ("output", "state"):
        env = gym.make(env_id, observation=obs_mode)
        obs, info = env.reset(seed=123)
        rows, rews, forces = [obs], [], []
        for k in range(600):
            a = np.array([0.15 * np.sin(0.05 * k) + 0.05 * np.cos(0.31 * k)], dtype=np.float32)
            obs, r, term, trunc, info = env.step(a)
            rows.append(obs); rews.append(r); forces.append((info["fin_force"], info["fin_moment"], info["tracking_error"]))
            assert not term
        key = f"{env_id}_{obs_mode}"
        out[key + "_obs"] = np.array(rows); out[key + "_reward"] = np.array(rews); out[key + "_info"] = np.array(forces)
        out[key + "_state"] = env.unwrapped.state
np.savez_compressed("tests/data/default_trajectories.npz", **out)
print({k: v.shape for k, v in out.items()})
