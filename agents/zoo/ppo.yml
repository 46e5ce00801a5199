# RL Zoo hyperparameters (rl_zoo3 format) for PPO on the RL ids of bauv_gym.wrappers:
#   python -m rl_zoo3.train --algo ppo --env BAUVDiveRL-v0 --gym-packages bauv_gym --conf-file agents/zoo/ppo.yml
# These are stock SB3 PPO settings (every PPO hyperparameter at its SB3 default) with 4 envs and
# 200k steps (204,800: 25 rollouts of 4 x 2048): the setting agents.acceptance measured (docs/rl.md,
# seed 0, on bauv_gym.sb3's native VecEnv): 18/20 nominal dive episodes and 20/20 yaw episodes
# reached within 5 %, none failed. The RL view needs no tuning beyond that (docs/rl.md says why).
# RL Zoo steps the envs in a DummyVecEnv (--vec-env subproc for processes); it cannot use the
# native VecEnv, so a Zoo run is slower than agents.acceptance / agents.tune at the same settings.
BAUVDiveRL-v0: &stock
  n_envs: 4
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'

BAUVYawRL-v0: *stock

# Realistic track (actuator lag and rate limit, sensors, disturbances; docs/model.md): same
# settings, not yet measured with them.
BAUVDiveRealisticRL-v0: *stock
BAUVYawRealisticRL-v0: *stock

# The dive view made for stock SAC (docs/rl.md, "BAUVDiveFinPeriodRL-v0"); stock PPO learns on it too.
BAUVDiveFinPeriodRL-v0: *stock
