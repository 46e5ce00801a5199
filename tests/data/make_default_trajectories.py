"""Write tests/data/default_trajectories.npz (run once, at commit 7b58800, from the repository root):

    python tests/data/make_default_trajectories.py
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from test_default_unchanged import STORED, replay  # noqa: E402

out = {}
for env_id in ("BAUVDive-v0", "BAUVYaw-v0"):
    for observation in ("output", "state"):
        out.update(replay(env_id, observation))
np.savez_compressed(STORED, **out)
print({k: v.shape for k, v in out.items()})
