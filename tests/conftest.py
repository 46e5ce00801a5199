import os

import pytest

import bauv_gym  # noqa: F401  (registers the envs)

ENV_IDS = ("BAUVDive-v0", "BAUVYaw-v0")

try:  # hypothesis profiles for tests/test_properties.py: "default" (make test), "long" (--hypothesis-profile=long)
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("default", max_examples=4, deadline=None)
    _hypothesis_settings.register_profile("long", max_examples=300, deadline=None)
    _hypothesis_settings.load_profile("default")  # the plugin's --hypothesis-profile, read after this file, overrides it
except ImportError:  # the test extra brings hypothesis; without it test_properties.py skips
    pass

# `make test` runs `pytest -n auto --dist loadgroup` (pytest-xdist): each test file stays on one
# worker (its module fixtures and numba compiles are built once), and the files that start a local
# Ray instance share one worker, so two Ray clusters never start side by side on one machine.
RAY_TEST_FILES = ("test_tune.py", "test_tune_classical.py")


def pytest_collection_modifyitems(config, items):
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        name = os.path.basename(str(item.path))
        item.add_marker(pytest.mark.xdist_group("ray" if name in RAY_TEST_FILES else name))


@pytest.fixture
def tune_in_process(monkeypatch):
    """agents.recipe's agents.tune runs in this process, its trials one after another through agents.trial.run_trial
    (what each Ray trial runs) instead of on a local Ray instance: the recipe tests check the recipe runner, and
    tests/test_tune.py checks the sweep on Ray. Other modules still run in their own process."""
    import agents.recipe
    import agents.tune
    from agents.trial import TrialSpec, run_trial

    def fit_one_by_one(args, configs):
        errors = []
        for config in configs:
            try:
                run_trial(TrialSpec(**config["spec"]), config["folder"])
            except Exception as err:  # a failed trial, as Ray Tune reports it
                errors.append(repr(err))
        return errors

    real_execute = agents.recipe._execute

    def execute(module_argv):
        if module_argv[0] != "agents.tune":
            return real_execute(module_argv)
        if agents.tune.main(module_argv[1:]) != 0:
            raise RuntimeError(f"{module_argv} failed")

    monkeypatch.chdir(agents.recipe.REPO)
    monkeypatch.setattr(agents.tune, "fit", fit_one_by_one)
    monkeypatch.setattr(agents.recipe, "_execute", execute)


@pytest.fixture
def numpy_kernels(monkeypatch):
    """The numpy path for every env of a test, with numba installed too: the few-step checks of the envs' bookkeeping
    use it (`@pytest.mark.usefixtures("numpy_kernels")`), and tests/test_vector.py checks the compiled kernels against
    the numpy ones (so no compile is repeated for them)."""
    from bauv_gym import accel, envs, vector

    monkeypatch.setattr(vector, "vector_step_kernel", lambda derivatives: accel.vector_step_kernel(derivatives, jit=False))
    use_kernels = envs.BAUVEnv._use_kernels
    monkeypatch.setattr(envs.BAUVEnv, "_use_kernels", lambda self, jit=None: use_kernels(self, False if jit is None else jit))
