"""Thesis controllers as policy baselines: `make_controller(name, env, **design)`."""

from __future__ import annotations

from typing import Any

from .base import Controller

_REGISTRY: dict[str, type[Controller]] = {}


def register_controller(cls: type[Controller]) -> type[Controller]:
    _REGISTRY[cls.name] = cls
    return cls


def controller_names() -> tuple[str, ...]:
    _load_all()
    return tuple(sorted(_REGISTRY))


def controller_class(name: str) -> type[Controller]:
    """The registered class (its `observation_mode`, `planes`, `observes`), without building it."""
    _load_all()
    if name not in _REGISTRY:
        raise ValueError(f"unknown controller {name!r}; valid names are {tuple(sorted(_REGISTRY))}")
    return _REGISTRY[name]


def make_controller(name: str, env, **design: Any) -> Controller:
    """Build the named controller for `env`, designed from its nominal parameters only."""
    return controller_class(name)(env, **design)


def _load_all() -> None:
    """Import the controller modules (each registers itself)."""
    import importlib
    import pkgutil

    for module in pkgutil.iter_modules(__path__):
        if module.name not in ("base",):
            importlib.import_module(f"{__name__}.{module.name}")


__all__ = ["Controller", "make_controller", "controller_class", "controller_names", "register_controller"]
