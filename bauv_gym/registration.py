"""The registered ids: entry points only, so registering imports no physics (gymnasium imports a module on make)."""

from gymnasium.envs.registration import register, registry

# The dive view on which stock SAC learns (docs/rl.md): one decision a fin period at 8 Hz, the shift-invariant features
# (observe_position=False), the learner reward centred (-100 on termination, the survival term's worth at gamma 0.99)
# and logarithmic in the cost rate. A view of its own (observation, decision rate, tolerance), not a version of BAUVDiveRL.
DIVE_FIN_PERIOD_RL = {"repeat": 16, "observe_position": False, "reward_offset": 0.0, "terminal_reward": -100.0,
                      "reward_kind": "log", "reward_tolerance": 0.02}

_IDS = (
    ("BAUVDive-v0", "Dive", {}),
    ("BAUVYaw-v0", "Yaw", {}),
    ("BAUVDiveRealistic-v0", "Dive", {"realism": "realistic"}),  # the realism layer's preset (docs/model.md)
    ("BAUVYawRealistic-v0", "Yaw", {"realism": "realistic"}),
)
for _env_id, _plane, _kwargs in _IDS:
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point=f"bauv_gym.envs:BAUV{_plane}Env",
            vector_entry_point=f"bauv_gym.vector:BAUV{_plane}VectorEnv",
            kwargs=_kwargs,
        )

# The RL view (bauv_gym.wrappers.RLWrapper over the raw env): normalised action, O(1) features, action repeat, learner reward
for _env_id, _plane, _kwargs in (
    ("BAUVDiveRL-v0", "dive", {}),
    ("BAUVYawRL-v0", "yaw", {}),
    ("BAUVDiveRealisticRL-v0", "dive", {"realism": "realistic"}),
    ("BAUVYawRealisticRL-v0", "yaw", {"realism": "realistic"}),
    ("BAUVDiveFinPeriodRL-v0", "dive", DIVE_FIN_PERIOD_RL),
):
    if _env_id not in registry:
        register(id=_env_id, entry_point="bauv_gym.wrappers:make_rl_env", kwargs={"plane": _plane, **_kwargs})

# Residual RL (bauv_gym.residual): the agent's action corrects servo k = 0's bias angle by at most
# correction_limit; the nominal ids' base has the thesis weights, the realistic ids' the realistic-tuned design.
# The entry point lives with the controllers (a string: gymnasium imports baselines on make, not here)
for _env_id, _plane, _kwargs in (
    ("BAUVDiveResidualRL-v0", "dive", {"base_design": "thesis"}),
    ("BAUVYawResidualRL-v0", "yaw", {"base_design": "thesis"}),
    ("BAUVDiveRealisticResidualRL-v0", "dive", {"realism": "realistic", "base_design": "tuned-realistic"}),
    ("BAUVYawRealisticResidualRL-v0", "yaw", {"realism": "realistic", "base_design": "tuned-realistic"}),
):
    if _env_id not in registry:
        register(id=_env_id, entry_point="baselines.residual_envs:make_residual_env", kwargs={"plane": _plane, **_kwargs})
