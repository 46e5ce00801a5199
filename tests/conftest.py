import bauv_gym  # noqa: F401  (registers the envs)

ENV_IDS = ("BAUVDive-v0", "BAUVYaw-v0")
