"""Write tests/data/default_trajectories.npz and, beside it, default_trajectories.json (what wrote it).

Run from the repository root after a deliberate change of the default envs' numbers:

    python tests/data/make_default_trajectories.py
"""

import json
import os
import platform
import sys
from datetime import datetime, timezone

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from test_default_unchanged import STORED, replay  # noqa: E402


def cpu_flags() -> list[str]:
    """The CPU's SIMD flags (Linux), which decide the kernels numpy's BLAS and numba pick."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            flags = next(line for line in cpuinfo if line.startswith("flags")).split(":", 1)[1].split()
    except (OSError, StopIteration):
        return []
    return sorted(flag for flag in flags if flag.startswith(("avx", "sse", "fma")))


def provenance() -> dict:
    import gymnasium
    import scipy

    try:
        import numba
        numba_version = numba.__version__
    except ImportError:
        numba_version = None
    return {
        "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": "python tests/data/make_default_trajectories.py",
        "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
        "gymnasium": gymnasium.__version__, "numba": numba_version,
        "jit_disabled": os.environ.get("BAUV_GYM_DISABLE_JIT", ""), "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE", ""),
        "machine": platform.machine(), "processor": platform.processor(), "cpu_flags": cpu_flags(),
    }


if __name__ == "__main__":
    out = {}
    for env_id in ("BAUVDive-v0", "BAUVYaw-v0"):
        for observation in ("output", "state"):
            out.update(replay(env_id, observation))
    np.savez_compressed(STORED, **out)
    with open(STORED.replace(".npz", ".json"), "w") as f:
        json.dump(provenance(), f, indent=1)
        f.write("\n")
    print({k: v.shape for k, v in out.items()})
