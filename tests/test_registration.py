"""bauv_gym.registration: every registered id makes without a warning, and registering imports no physics."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import pytest

import bauv_gym  # noqa: F401  (registration)

BAUV_IDS = sorted(env_id for env_id in gym.registry if env_id.startswith("BAUV"))


def test_the_ids_are_registered():
    assert {"BAUVDive-v0", "BAUVYaw-v0", "BAUVDiveFinPeriodRL-v0"} <= set(BAUV_IDS)
    assert len(BAUV_IDS) == 13


@pytest.mark.parametrize("env_id", BAUV_IDS)
def test_make_emits_no_warning(env_id):
    # gymnasium warns on make of an id with a newer version registered: a view of another kind needs its own name
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        env.reset(seed=0)
        env.close()


def test_a_newer_version_would_warn():
    # negative control: the check above can fail (gymnasium's deprecation warning for an old version)
    gym.register(id="BAUVWarnProbe-v0", entry_point="bauv_gym.envs:BAUVDiveEnv")
    gym.register(id="BAUVWarnProbe-v1", entry_point="bauv_gym.envs:BAUVDiveEnv")
    try:
        with pytest.warns(Warning, match="out of date"):
            gym.make("BAUVWarnProbe-v0")
    finally:
        del gym.registry["BAUVWarnProbe-v0"], gym.registry["BAUVWarnProbe-v1"]


def test_import_registers_without_loading_the_physics():
    code = ("import sys, bauv_gym, gymnasium as gym; assert 'BAUVDive-v0' in gym.registry; "
            "print(sorted(m for m in ('bauv_gym.envs', 'numba', 'scipy', 'matplotlib', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# ----- the ids with their documented entry points and kwargs (README.md's lists, docs/rl.md), written out here, not read -----
# back from the registry
ENV_IDS = {  # id -> (entry point, vector entry point or None, kwargs)
    "BAUVDive-v0": ("bauv_gym.envs:BAUVDiveEnv", "bauv_gym.vector:BAUVDiveVectorEnv", {}),
    "BAUVYaw-v0": ("bauv_gym.envs:BAUVYawEnv", "bauv_gym.vector:BAUVYawVectorEnv", {}),
    "BAUVDiveRealistic-v0": ("bauv_gym.envs:BAUVDiveEnv", "bauv_gym.vector:BAUVDiveVectorEnv", {"realism": "realistic"}),
    "BAUVYawRealistic-v0": ("bauv_gym.envs:BAUVYawEnv", "bauv_gym.vector:BAUVYawVectorEnv", {"realism": "realistic"}),
    "BAUVDiveRL-v0": ("bauv_gym.wrappers:make_rl_env", None, {"plane": "dive"}),
    "BAUVYawRL-v0": ("bauv_gym.wrappers:make_rl_env", None, {"plane": "yaw"}),
    "BAUVDiveRealisticRL-v0": ("bauv_gym.wrappers:make_rl_env", None, {"plane": "dive", "realism": "realistic"}),
    "BAUVYawRealisticRL-v0": ("bauv_gym.wrappers:make_rl_env", None, {"plane": "yaw", "realism": "realistic"}),
    "BAUVDiveFinPeriodRL-v0": ("bauv_gym.wrappers:make_rl_env", None,
                      {"plane": "dive", "repeat": 16, "observe_position": False, "reward_offset": 0.0, "terminal_reward": -100.0,
                       "reward_kind": "log", "reward_tolerance": 0.02}),
    "BAUVDiveResidualRL-v0": ("baselines.residual_envs:make_residual_env", None, {"plane": "dive", "base_design": "thesis"}),
    "BAUVYawResidualRL-v0": ("baselines.residual_envs:make_residual_env", None, {"plane": "yaw", "base_design": "thesis"}),
    "BAUVDiveRealisticResidualRL-v0": ("baselines.residual_envs:make_residual_env", None,
                                       {"plane": "dive", "realism": "realistic", "base_design": "tuned-realistic"}),
    "BAUVYawRealisticResidualRL-v0": ("baselines.residual_envs:make_residual_env", None,
                                      {"plane": "yaw", "realism": "realistic", "base_design": "tuned-realistic"}),
}


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_each_id_is_registered_with_its_entry_points_and_kwargs(env_id):
    spec = gym.spec(env_id)
    entry, vector_entry, kwargs = ENV_IDS[env_id]
    assert (spec.entry_point, spec.vector_entry_point, spec.kwargs) == (entry, vector_entry, kwargs)


def test_no_other_bauv_id_is_registered():
    assert sorted(k for k in gym.registry if k.startswith("BAUV")) == sorted(ENV_IDS)
