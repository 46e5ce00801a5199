"""baselines/mpc.py's per-step bookkeeping on the env it was designed for (mutation run 7).

On the linear env with the nominal fins the MPC's periodic model is the plant itself, so its disturbance observer sees only
the float32 rounding of the observed state; and the fin phase it reads from obs[3:5] is the step index mod 16.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("osqp")

import bauv_gym  # noqa: E402, F401  (registration)
from baselines import make_controller  # noqa: E402


@pytest.mark.parametrize("env_id", ["BAUVDive-v0", "BAUVYaw-v0"])
def test_on_its_own_model_the_mpc_observer_sees_no_disturbance_and_reads_the_fin_phase(env_id):
    env = gym.make(env_id, model="linear", observation="state", fin_uncertainty=0.0)
    controller = make_controller("mpc", env)
    obs, _ = env.reset(seed=0, options={"target": 0.5 if env_id == "BAUVDive-v0" else 0.2})
    controller.reset()
    phases, moved = [], 0.0
    for _ in range(20):
        beta = controller.act(obs)
        moved = max(moved, abs(beta))
        obs = env.step(np.array([beta]))[0]
        phases.append(int(controller._episodes.previous[1][0]))
    assert phases == [k % 16 for k in range(20)]
    # the commands are not small (a wrong sign on B beta in the prediction would show as a residual of about B beta) ...
    assert moved > 0.05
    # ... and the estimate stays at the rounding of float32 observations (about 1e-8 here)
    assert np.abs(controller._episodes.d).max() < 1e-6
