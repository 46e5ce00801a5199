"""bauv_gym: Gymnasium environments for pectoral-fin BAUVs (Ramasamy 2009 MSc thesis)."""

from gymnasium.envs.registration import register, registry

from .envs import BAUVDiveEnv, BAUVYawEnv

__all__ = ["BAUVDiveEnv", "BAUVYawEnv"]
__version__ = "0.1.0"

for _env_id, _plane in (("BAUVDive-v0", "Dive"), ("BAUVYaw-v0", "Yaw")):
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point=f"bauv_gym.envs:BAUV{_plane}Env",
            vector_entry_point=f"bauv_gym.vector:BAUV{_plane}VectorEnv",
        )
