"""Start-up: the compiled kernels' disk cache (bauv_gym._kernels), what a first step compiles, what `import bauv_gym` imports.

The mechanism, not the speed (benchmarks/speed.py --only first-step times it): a second process loads the kernels
from the cache, with the same numbers as the process that compiled them; a single env compiles its step alone; the
stamp covers every module the kernels run; no cache directory means no cache, not an error.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bauv_gym import accel
from bauv_gym.references import CommandFilter

ROOT = Path(__file__).resolve().parents[1]
needs_jit = pytest.mark.skipif(not accel.JIT_ENABLED, reason="numba not installed or disabled")

# One process: a single env and a vector env of 3 for some steps (termination-prone actions), the trajectory as exact
# floats (float.hex), each kernel's cache hits and misses, and which kernels it compiled or loaded at all.
TRAJECTORY = """
import json, sys
import numpy as np, gymnasium as gym
import bauv_gym
rows = []
single = gym.make("BAUVDive-v0")
obs, _ = single.reset(seed=3)
vector = gym.make_vec("BAUVYaw-v0", num_envs=3, realism="realistic")
vobs, _ = vector.reset(seed=3)
rng = np.random.default_rng(0)
for k in range(60):
    action = rng.uniform(-1.3, 1.3, size=(3, 1))
    obs, reward, terminated, truncated, _ = single.step(action[0].astype(np.float32))
    vobs, vreward, *_ = vector.step(action)
    rows += [float(v).hex() for v in [*obs, reward, *vobs.ravel(), *vreward]]
    if terminated or truncated:
        single.reset()
"""
STATS = """
from bauv_gym import _kernels
stats = {name: [sum(getattr(_kernels, name).stats.cache_hits.values()), sum(getattr(_kernels, name).stats.cache_misses.values())]
         for name in ("dive_nonlinear_step", "yaw_vector_step")}
print(json.dumps({"rows": rows, "stats": stats, "stamp": _kernels._sources_stamp()}))
"""

# A single nominal env's first step: what it imports and which kernels exist afterwards.
FIRST_STEP = """
import json, sys
import bauv_gym
imported = {name: name in sys.modules for name in ("numba", "scipy.signal", "scipy.linalg", "scipy.stats")}
import numpy as np, gymnasium as gym
env = gym.make("BAUVDive-v0")
env.reset(seed=0)
env.step(np.zeros(1, np.float32))
from bauv_gym import _kernels
from numba.core.registry import CPUDispatcher
kernels = sorted(name for name, value in vars(_kernels).items() if isinstance(value, CPUDispatcher) and value.signatures)
print(json.dumps({"imported": imported, "scipy.signal after": "scipy.signal" in sys.modules, "kernels": kernels}))
"""


def _run(code: str, cache_dir: Path, **env) -> dict:
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=900,
                            env={**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), **env})
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@needs_jit
def test_a_second_process_loads_the_kernels_from_the_cache_with_the_same_numbers(tmp_path):
    """The first process (empty cache directory) compiles and writes the cache; the second compiles nothing, loads every
    kernel it runs, and steps to the same bits (single env, and the vector env's kernel with realism on)."""
    for attempt in range(3):  # again where a source was edited between the two processes (a shared working tree)
        cache = tmp_path / str(attempt)
        fresh = _run(TRAJECTORY + STATS, cache)
        assert all(hits == 0 and misses >= 1 for hits, misses in fresh["stats"].values()), fresh["stats"]
        written = sorted(p.name for p in cache.rglob("*") if p.is_file())
        assert any(name.startswith("_kernels.dive_nonlinear_step-") and name.endswith(".nbi") for name in written), written
        assert any(name.startswith("_kernels.yaw_vector_step-") and name.endswith(".nbc") for name in written), written
        cached = _run(TRAJECTORY + STATS, cache)
        if cached["stamp"] == fresh["stamp"]:
            break
    assert {name: [misses, 0] for name, (_, misses) in fresh["stats"].items()} == cached["stats"]  # each compiled one loaded
    assert cached["rows"] == fresh["rows"]
    numpy_path = _run(TRAJECTORY + "print(json.dumps({'rows': rows}))", cache, BAUV_GYM_DISABLE_JIT="1")
    np.testing.assert_allclose([float.fromhex(v) for v in numpy_path["rows"]], [float.fromhex(v) for v in fresh["rows"]], rtol=0, atol=1e-12)


@needs_jit
def test_a_single_env_compiles_its_step_alone_and_import_stays_light(tmp_path):
    """`import bauv_gym` imports neither numba nor scipy's signal / linalg / stats; a nominal single env's first step
    loads its step kernel alone, not the vector or realism kernels."""
    out = _run(FIRST_STEP, tmp_path)
    assert out["imported"] == {"numba": False, "scipy.signal": False, "scipy.linalg": False, "scipy.stats": False}
    assert not out["scipy.signal after"]
    assert out["kernels"] == ["dive_nonlinear_step"]


@needs_jit
def test_the_cache_stamp_covers_every_module_the_kernels_run():
    """numba checks an entry against its own file only: the stamp hashes every physics module (an edit to any makes the
    cache stale), and every locator of the kernels uses it."""
    from bauv_gym import _kernels

    modules = set(_kernels.source_modules())
    physics = {"actuator", "disturbances", "dynamics", "fins", "integrate", "params", "realism", "sensors", "stepping", "task"}
    assert {f"bauv_gym.{name}" for name in physics} | {"bauv_gym._kernels"} <= modules
    assert not {"bauv_gym.envs", "bauv_gym.vector", "bauv_gym.wrappers"} & modules  # their edits keep the cache
    locator = _kernels.dive_nonlinear_step._cache._impl.locator
    assert isinstance(locator, _kernels._Stamped) and locator.get_source_stamp() == _kernels._sources_stamp()


@needs_jit
def test_no_writable_cache_directory_compiles_without_a_cache(monkeypatch):
    import numba.core.caching

    from bauv_gym import _kernels

    monkeypatch.setattr(_kernels._CacheImpl, "_locator_classes", [])  # as if no directory could be written

    @_kernels._njit()
    def doubled(x):
        return 2.0 * x

    assert isinstance(doubled._cache, numba.core.caching.NullCache) and doubled(1.5) == 3.0


@needs_jit
def test_compiled_square_is_pythons_pow():
    """task.square compiled calls libm's pow as Python's x ** 2 does, not x * x (they differ in about 1 case in 2000)."""
    import numba

    from bauv_gym import _kernels, task

    assert _kernels.N_DIVE  # (importing it registers task.square's overload)
    square = numba.njit(lambda x: task.square(x))
    rng = random.Random(1)
    xs = [2.5079750026002667] + [rng.uniform(-10.0, 10.0) for _ in range(20_000)]
    assert any(x * x != x**2 for x in xs)
    assert all(square(x) == x**2 for x in xs)


def test_the_default_filter_terms_are_scipys():
    """CommandFilter()'s stored step-response terms (no scipy.signal at make) are scipy.signal.residue's."""
    stored, computed = CommandFilter().step_response_terms(), CommandFilter().residue_terms()
    for a, b in zip(stored, computed):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=0)
    other = CommandFilter(zeta=0.8)
    assert not np.allclose(other.step_response_terms()[1], stored[1])
