"""What bounds the vector env's model="linear" step: CPU time per vehicle of its parts, one thread, in one process.

    python -m benchmarks.studies.linear_bounds            # dive, N = 4096, about 1 min (numba compiles six kernels)
    python -m benchmarks.studies.linear_bounds --plane yaw

Prints ns of one thread's CPU time (time.thread_time, best of --rounds bursts, so that other processes' load counts
less) per vehicle and step for: the env's step; its step kernel alone (stepping.vector_step on the env's own arrays,
the fin-phase column turning as in the env); the same kernel compiled with the observation (task.write_observation),
the info rows (stepping.step_info) or the reward and termination (task.end_of_step) replaced by a no-op, one at a
time; and the plant update alone (stepping.vector_hold_update, eq. 6.4). The no-op kernels are clones of
stepping.vector_step with one name resolved to the no-op, so everything else is the code the env runs. Needs numba.
Writes nothing.
"""

from __future__ import annotations

import argparse
import os
import time
import types

import numpy as np


def _noop_observation(out, vehicle, x, bias, noise, step_index, target, applied, o):
    return None


def _noop_info(info, vehicle, x, step_index, target, bias_angle, applied, f_p, m_p, load_force, load_moment, current, control_period,
               reference_shape, output_index):
    return None


def _noop_end_of_step(x, envelope, output_index, reference, time, bias_angle, p):
    return 0.0, False


def _with_globals(func, names: dict):
    """A copy of `func` whose global names in `names` resolve to those values (for numba, which reads globals at compile time)."""
    return types.FunctionType(func.__code__, dict(func.__globals__, **names), func.__name__, func.__defaults__, func.__closure__)


def _best_ns(call, vehicles: int, rounds: int, burst: int) -> float:
    best = float("inf")
    for _ in range(rounds):
        start = time.thread_time()
        for k in range(burst):
            call(k)
        best = min(best, (time.thread_time() - start) / burst)
    return best / vehicles * 1e9


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--plane", choices=("dive", "yaw"), default="dive")
    parser.add_argument("--num-envs", type=int, default=4096, choices=(1024, 4096, 16384))
    parser.add_argument("--rounds", type=int, default=15, choices=range(1, 1001), metavar="1..1000")
    args = parser.parse_args(argv)
    import gymnasium as gym
    import numba

    from bauv_gym import accel, stepping

    if not accel.JIT_ENABLED:
        parser.error("needs numba (the kernels are what it measures)")
    numba.set_num_threads(1)
    n = args.num_envs
    env = gym.make_vec("BAUVDive-v0" if args.plane == "dive" else "BAUVYaw-v0", num_envs=n, model="linear")
    env.reset(seed=0)
    base = env.unwrapped
    action = np.zeros((n, 1), dtype=np.float32)
    captured: list[tuple] = []
    kernel = base._step_kernel
    base._step_kernel = lambda *a: (captured.append(a), kernel(*a))
    env.step(action)
    base._step_kernel = kernel
    x, *rest = captured[0]
    column_at = 4  # the argument `column` of stepping.vector_step after x (rates is bound)
    periods = base._loads.shape[0]

    accel.vector_step_kernel(base.template.spec_plane.derivatives)  # registers the physics functions with numba
    rates = numba.njit(accel._RATES[base.template.spec_plane.derivatives])

    def clone(**noop):
        """stepping.vector_step compiled with the names in `noop` resolved to them (and linear_step, which calls
        end_of_step): not cached, this benchmark's own variant; every other callee is the env's."""
        names = {name: numba.njit(func) for name, func in noop.items()}
        if "end_of_step" in names:
            names["linear_step"] = numba.njit(_with_globals(stepping.linear_step, names))
        compiled = numba.njit(_with_globals(stepping.vector_step, names), _nrt=False)
        return lambda *a: compiled(rates, *a)

    def on_arrays(step):
        def call(k):
            rest[column_at] = k % periods
            step(x, *rest)
        return call

    results = {"env step": _best_ns(lambda k: env.step(action), n, args.rounds, 20)}
    variants = {"step kernel alone": kernel, "kernel, no observation": clone(write_observation=_noop_observation),
                "kernel, no info rows": clone(step_info=_noop_info), "kernel, no reward / termination": clone(end_of_step=_noop_end_of_step)}
    for name, step in variants.items():
        on_arrays(step)(0)  # compiles
        results[name] = _best_ns(on_arrays(step), n, args.rounds, 20)
    hold, beta = accel.hold_update_kernel(), np.zeros(n)
    arrays = (base._A_d, base._B_table, base._D_table)
    hold(x, *arrays, 0, beta, *base._scratch[1:])
    results["plant update alone (vector_hold_update)"] = _best_ns(lambda k: hold(x, *arrays, k % periods, beta, *base._scratch[1:]), n, args.rounds, 20)
    print(f"model='linear', {args.plane}, N = {n}, 1 thread, ns of CPU per vehicle and step (best of {args.rounds}), "
          f"load average {os.getloadavg()[0]:.1f}:")
    for name, value in results.items():
        print(f"  {name:<42} {value:7.1f}")
    return results


if __name__ == "__main__":
    main()
