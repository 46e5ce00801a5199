"""Optional numba compilation of the control step, from the same source functions.

Nothing here restates an equation or a step: the kernels (bauv_gym._kernels) are module-level numba functions that
call the functions of ``stepping`` / ``integrate`` / ``dynamics`` / ``realism`` / ``task`` / ``fins`` themselves,
registered with numba, so the single env (one vehicle) and the vector env (a ``numba.prange`` loop over vehicles,
``stepping.vector_step``) run the very code the numpy path runs. Without numba, or with ``BAUV_GYM_DISABLE_JIT=1`` in
the environment, the kernels are the plain functions (the vector env then calls ``stepping.batch_step`` on arrays) and
the numbers are the same (tests check).

Start-up: numba is imported at the first kernel an env asks for (not at ``import bauv_gym``), and each kernel is
compiled at its first call, so an env compiles only what it runs. Compiled kernels are cached on disk, stamped with a
hash of the package's sources (bauv_gym._kernels says where and why): a later process loads them in milliseconds; a
fresh cache (or an edit to any physics module) costs seconds of compilation once.

Threads: the vector kernel runs on numba's thread pool, ``NUMBA_NUM_THREADS`` (default: all cores) threads; set it
before the first import of numba, e.g. ``NUMBA_NUM_THREADS=1``, or call ``numba.set_num_threads(k)`` at run time
(k <= NUMBA_NUM_THREADS). Importing this module sets ``OMP_WAIT_POLICY=PASSIVE`` unless it is set (see below).
docs/speed.md has the figures.
"""

from __future__ import annotations

import functools
import os
from types import ModuleType
from typing import Any, Callable, NamedTuple

import numpy as np

from . import dynamics, realism, stepping, task

DISABLE_JIT_ENV_VAR = "BAUV_GYM_DISABLE_JIT"

# numba's OpenMP threads otherwise spin, then sleep, between parallel regions: on a loaded machine a region then waits
# milliseconds for a descheduled thread (measured: 7 ms against 6 us passive). Set before numba starts its threads.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def _disabled() -> bool:
    return os.environ.get(DISABLE_JIT_ENV_VAR, "0").strip().lower() not in ("", "0", "false", "no")


@functools.cache
def _numba() -> ModuleType | None:
    """numba (the optional extra "fast"), imported on first use: it costs about half a second; None without it."""
    try:
        import numba
    except ImportError:  # pragma: no cover - exercised by tests/test_vector.py in a subprocess
        return None
    return numba


def __getattr__(name: str) -> Any:
    """`numba` (the module or None) and JIT_ENABLED, computed on first use so that importing accel imports no numba."""
    if name == "numba":
        return _numba()
    if name == "JIT_ENABLED":
        return not _disabled() and _numba() is not None
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _jit(jit: bool | None) -> bool:
    if jit is None:
        return not _disabled() and _numba() is not None
    return bool(jit) and _numba() is not None


def _kernels() -> ModuleType:
    from . import _kernels  # imports numba and registers the physics functions with it; compiles nothing

    return _kernels


RATES = {dynamics.dive_derivatives: "dive", dynamics.yaw_derivatives: "yaw"}  # the plane of a derivatives function
_RATES = {dynamics.dive_derivatives: dynamics.dive_rates, dynamics.yaw_derivatives: dynamics.yaw_rates}
_KERNELS: dict[tuple[Any, ...], Any] = {}


def single_step_kernel(derivatives, coefficient_type: type[NamedTuple], model: str, jit: bool | None = None) -> Callable:
    """One vehicle's whole control step after its stage inputs (stepping.nonlinear_step / linear_step), one call.

    nonlinear: `step(x, inputs, loads, coefficient_array, envelope, settings, output_index, reference, time, bias_angle)`;
    linear: `step(x, work, A_d, B_d, D_d, inputs, loads, envelope, settings, output_index, reference, time, bias_angle)`;
    settings = [h, d_cg, error_scale, max_bias_angle, control_period, episode_duration] (few arguments: numba's
    dispatch costs about 70 ns an argument, the physics of a step about 1 us). Returns (reward, terminated, f_p, m_p);
    x is advanced in place.
    """
    jit = _jit(jit)
    key = ("single", derivatives, coefficient_type, model, jit)
    if key in _KERNELS:
        return _KERNELS[key]
    if jit:
        kernels = _kernels()
        step = kernels.linear_step if model == "linear" else getattr(kernels, f"{RATES[derivatives]}_nonlinear_step")
    else:
        rates = _RATES[derivatives]

        def reward_params(settings):
            return task.RewardParams(*(float(v) for v in settings[2:6]))

        if model == "nonlinear":

            def plain(x, inputs, loads, coefficient_array, envelope, settings, output_index, reference, time, bias_angle):
                return stepping.nonlinear_step(rates, x, inputs, loads, settings[0], coefficient_type(*coefficient_array.tolist()), envelope,
                                               output_index, reference, time, bias_angle, reward_params(settings), settings[1])

        else:

            def plain(x, work, A_d, B_d, D_d, inputs, loads, envelope, settings, output_index, reference, time, bias_angle):
                return stepping.linear_step(x, work, A_d, B_d, D_d, inputs, loads, envelope, output_index, reference, time, bias_angle,
                                            reward_params(settings), settings[1])

        def step(*args):
            with np.errstate(over="ignore", invalid="ignore"):  # as compiled code: a vehicle past its envelope may overflow
                return plain(*args)

    _KERNELS[key] = step
    return step


PARALLEL_MIN_VEHICLES = 1024  # below this a step is too short (< ~0.3 ms) to gain from a second thread


def _threaded(serial: Callable, parallel: Callable) -> Callable:
    """`step(x, ...)` (x (n, N)): `parallel` (the vehicle loop on numba's threads) from PARALLEL_MIN_VEHICLES vehicles on
    with more than one thread, else `serial`; each compiles (or loads from the cache) at its first call."""
    numba = _numba()

    def step(x, *args):
        kernel = parallel if x.shape[1] >= PARALLEL_MIN_VEHICLES and numba.get_num_threads() > 1 else serial
        return kernel(x, *args)

    return step


def vector_step_kernel(derivatives, jit: bool | None = None) -> Callable:
    """stepping.vector_step compiled (or stepping.batch_step, the numpy path), the plane's rates bound.

    `step(x, command, step_index, ...)`: the arguments of stepping.vector_step after `rates`. From
    PARALLEL_MIN_VEHICLES vehicles on, and with numba.get_num_threads() > 1, the vehicle loop is a prange
    over numba's threads; smaller batches run the same code on the calling thread.
    """
    jit = _jit(jit)
    key = ("vector", derivatives, jit)
    if key not in _KERNELS:
        if jit:
            kernels, plane = _kernels(), RATES[derivatives]
            step = _threaded(getattr(kernels, f"{plane}_vector_step"), getattr(kernels, f"{plane}_vector_step_parallel"))
        else:
            rates = _RATES[derivatives]

            def step(*args):
                return stepping.batch_step(rates, *args)

        _KERNELS[key] = step
    return _KERNELS[key]


def hold_update_kernel(jit: bool | None = None) -> Callable:
    """stepping.vector_hold_update compiled as vector_step_kernel compiles stepping.vector_step (prange from
    PARALLEL_MIN_VEHICLES vehicles on), or the plain loop: the plant update of model="linear" alone (benchmarks.speed)."""
    jit = _jit(jit)
    key = ("hold_update", jit)
    if key not in _KERNELS:
        if jit:
            kernels = _kernels()
            _KERNELS[key] = _threaded(kernels.vector_hold_update, kernels.vector_hold_update_parallel)
        else:
            _KERNELS[key] = stepping.vector_hold_update
    return _KERNELS[key]


_net_fin_load_of_row = stepping.net_fin_load_at


def net_fin_load_kernel(jit: bool | None = None) -> Callable:
    """`(table_row, bias_angle, d_cg) -> (f_p, m_p)`: stepping.net_fin_load_at (fins.fin_load, fins.net_fin_load), with or
    without the JIT in numpy: it runs once a reset (the single env's first info, the vector env's reset rows, on arrays),
    where numpy costs microseconds and compiling it a second or more of a fresh process (loading it, tens of ms)."""
    return _net_fin_load_of_row


def stage_inputs_kernel(jit: bool | None = None) -> Callable:
    """realism.fill_stage_inputs, compiled with the actuator and disturbance functions it calls, or not."""
    return _kernels().fill_stage_inputs if _jit(jit) else realism.fill_stage_inputs
