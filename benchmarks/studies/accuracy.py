"""RK4 sub-stepping against scipy's solve_ivp over open-loop excitation.

    python -m benchmarks.studies.accuracy
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import scipy.integrate

import bauv_gym  # noqa: F401
from bauv_gym.fins import fin_load, fin_load_table

CASES = (("BAUVDive-v0", 0.01), ("BAUVYaw-v0", 0.002))  # bias amplitude (rad): yaw is open-loop unstable


def rk4_vs_solve_ivp(env_id: str, amplitude: float, duration: float = 10.0, **env_kwargs) -> np.ndarray:
    """Max |x_rk4 - x_ref| / max |x_ref| per state over `duration` s of beta = A sin(0.7 t), held per
    control step; reference: solve_ivp (DOP853, rtol 1e-10) from step to step on the same equations."""
    env = gym.make(env_id, **env_kwargs).unwrapped
    env.reset(seed=1, options={"fin_scale": 1.0, "target": 0.0})
    plane, c = env.spec_plane, env._coefficients
    fins, omega = env.true_plant.fins, env.nominal_plant.fin_omega

    def rhs(t, x, beta):
        force, moment = fin_load(fin_load_table(fins, omega, t), beta)
        return plane.derivatives(x, force, moment, c)

    x_ref = env.state
    ours, ref = [], []
    dt = env.control_period
    for k in range(int(round(duration / dt))):
        beta = amplitude * np.sin(0.7 * k * dt)
        env.step(np.array([beta]))
        sol = scipy.integrate.solve_ivp(rhs, (k * dt, (k + 1) * dt), x_ref, args=(beta,), rtol=1e-10, atol=1e-13,
                                        method="DOP853")
        x_ref = sol.y[:, -1]
        ours.append(env.state)
        ref.append(x_ref)
    ours, ref = np.array(ours), np.array(ref)
    return np.max(np.abs(ours - ref), axis=0) / np.max(np.abs(ref), axis=0)


def main() -> None:
    for env_id, amplitude in CASES:
        for substeps in (None, 2):
            rel = rk4_vs_solve_ivp(env_id, amplitude, substeps=substeps)
            label = "default" if substeps is None else str(substeps)
            print(f"{env_id} substeps={label}: max relative state error {rel.max():.3g}  per state {np.array2string(rel, precision=2)}")


if __name__ == "__main__":
    main()
