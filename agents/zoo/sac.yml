# RL Zoo hyperparameters (rl_zoo3 format) for SAC on the RL ids of bauv_gym.wrappers:
#   python -m rl_zoo3.train --algo sac --env BAUVDiveRL-v0 --gym-packages bauv_gym --conf-file agents/zoo/sac.yml
# Stock SB3 SAC (every hyperparameter at its SB3 default: buffer 1e6, batch 256, learning_starts
# 100, automatic entropy coefficient), one env, the issue's 200k-step budget. Measured results of
# stock SAC on these ids (agents.acceptance, the same SB3 defaults): docs/rl.md, "Stock SAC on the RL ids".
BAUVDiveRL-v0: &stock
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'

BAUVYawRL-v0: *stock
BAUVDiveRealisticRL-v0: *stock
BAUVYawRealisticRL-v0: *stock
# The dive view on which stock SAC reaches the set point (16-step repeat, shift-invariant features, centred log
# reward; docs/rl.md, "BAUVDiveFinPeriodRL-v0": 100 / 100 / 90 % of the nominal episodes over three seeds, measured with
# agents.acceptance on the native VecEnv):
#   python -m rl_zoo3.train --algo sac --env BAUVDiveFinPeriodRL-v0 --gym-packages bauv_gym --conf-file agents/zoo/sac.yml
BAUVDiveFinPeriodRL-v0: *stock
