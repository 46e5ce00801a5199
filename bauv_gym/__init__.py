"""bauv_gym: Gymnasium environments for pectoral-fin BAUVs (Ramasamy 2009 MSc thesis)."""

from . import registration  # noqa: F401  (registers the ids)

__all__ = ["BAUVDiveEnv", "BAUVYawEnv"]
__version__ = "0.1.0"


def __getattr__(name: str):
    """The env classes on first use: registering the ids needs no physics, so `import bauv_gym` stays light."""
    if name in __all__:
        from . import envs

        return getattr(envs, name)
    raise AttributeError(f"module 'bauv_gym' has no attribute {name!r}")
