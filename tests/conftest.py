import os

import pytest

import bauv_gym  # noqa: F401  (registers the envs)

ENV_IDS = ("BAUVDive-v0", "BAUVYaw-v0")

# `make test` runs `pytest -n auto --dist loadgroup` (pytest-xdist): each test file stays on one
# worker (its module fixtures and numba compiles are built once), and the files that start a local
# Ray instance share one worker, so two Ray clusters never start side by side on one machine.
RAY_TEST_FILES = ("test_recipe.py", "test_tune.py", "test_tune_classical.py")


def pytest_collection_modifyitems(config, items):
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        name = os.path.basename(str(item.path))
        item.add_marker(pytest.mark.xdist_group("ray" if name in RAY_TEST_FILES else name))
