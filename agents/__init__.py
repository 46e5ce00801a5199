"""PPO agents (stable-baselines3) for BAUVDive-v0 and BAUVYaw-v0. Needs the `rl` extra.

`load_policy(path, env)` runs any saved SB3 model on the raw env (agents.loader)."""

from __future__ import annotations

from typing import Any

__all__ = ["TrainedPolicy", "load_policy"]


def __getattr__(name: str) -> Any:  # lazily: `import agents` (its plumbing modules) loads neither baselines nor SB3
    if name in __all__:
        from . import loader

        return getattr(loader, name)
    raise AttributeError(f"module 'agents' has no attribute {name!r}")
