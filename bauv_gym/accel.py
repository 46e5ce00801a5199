"""Optional numba compilation of the control step, from the same source functions.

Nothing here restates an equation: :func:`control_step_kernel` compiles
``integrate.rk4_control_step`` and the plane's ``dynamics`` function (and the
``fins`` helpers they call) with numba, so the single env (state shape (n,))
and the vector env (shape (n, N)) run the very code the pure-numpy path runs.
Without numba, or with ``BAUV_GYM_DISABLE_JIT=1`` in the environment, the
kernel is the plain numpy function and the numbers are the same (tests check).
"""

from __future__ import annotations

import os
import types
from typing import Any, Callable, NamedTuple

import numpy as np

from . import actuator, disturbances, fins, integrate, realism

DISABLE_JIT_ENV_VAR = "BAUV_GYM_DISABLE_JIT"

try:  # optional extra "fast"
    import numba
except ImportError:  # pragma: no cover - exercised by tests/test_vector.py in a subprocess
    numba = None

JIT_ENABLED = numba is not None and os.environ.get(DISABLE_JIT_ENV_VAR, "0").strip().lower() in ("", "0", "false", "no")

ControlStep = Callable[[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray], np.ndarray]


def _compiled(func, **compiled_globals):
    """numba.njit of `func` with the named globals swapped for their compiled versions.

    numba cannot call a plain Python function from compiled code, so the clone
    shares `func`'s code object and differs only in what names like
    `net_fin_load` resolve to. No caching: a cache keyed on this file would not
    notice an edit to dynamics.py; compilation costs about a second per kernel.
    """
    namespace = dict(func.__globals__, **compiled_globals)
    clone = types.FunctionType(func.__code__, namespace, func.__name__, func.__defaults__, func.__closure__)
    return numba.njit(clone)


def _unpacker(coefficient_type: type[NamedTuple]):
    """Compiled `array -> coefficient_type(*array)`: numba unboxes a float array far faster than a NamedTuple."""
    fields = ", ".join(f"a[{i}]" for i in range(len(coefficient_type._fields)))
    namespace: dict[str, Any] = {"coefficient_type": coefficient_type}
    exec(f"def unpack(a):\n    return coefficient_type({fields})\n", namespace)  # noqa: S102 - fixed template
    return numba.njit(namespace["unpack"])


_KERNELS: dict[tuple[Any, type, bool], ControlStep] = {}


def control_step_kernel(derivatives, coefficient_type: type[NamedTuple], jit: bool | None = None) -> ControlStep:
    """`step(x, stage_inputs, stage_loads, h, coefficient_array) -> x_next`: one control step of RK4.

    Same arguments as ``integrate.rk4_control_step`` except that the coefficients
    come as ``np.array(coefficients)``. `jit=None` follows :data:`JIT_ENABLED`;
    `jit=False` gives the pure-numpy reference path.
    """
    jit = JIT_ENABLED if jit is None else (bool(jit) and numba is not None)
    key = (derivatives, coefficient_type, jit)
    if key in _KERNELS:
        return _KERNELS[key]
    if jit:
        fin_load = numba.njit(fins.fin_load)
        net_fin_load = numba.njit(fins.net_fin_load)
        rhs = _compiled(derivatives, net_fin_load=net_fin_load)
        rk4 = _compiled(integrate.rk4_control_step, fin_load=fin_load)
        unpack = _unpacker(coefficient_type)

        @numba.njit
        def step(x, stage_inputs, stage_loads, h, coefficient_array):
            return rk4(rhs, x, stage_inputs, stage_loads, h, unpack(coefficient_array))

    else:

        def step(x, stage_inputs, stage_loads, h, coefficient_array):
            coefficients = coefficient_type(*coefficient_array.tolist())
            with np.errstate(over="ignore", invalid="ignore"):  # as compiled code: a vehicle past its envelope may overflow
                return integrate.rk4_control_step(derivatives, x, stage_inputs, stage_loads, h, coefficients)

    _KERNELS[key] = step
    return step


def _net_fin_load_of_row(table_row, bias_angle, d_cg):
    force, moment = fin_load(table_row, bias_angle)
    return net_fin_load(force, moment, d_cg)


fin_load, net_fin_load = fins.fin_load, fins.net_fin_load  # the names _net_fin_load_of_row calls


_NET_FIN_LOAD: dict[bool, Callable] = {}


def net_fin_load_kernel(jit: bool | None = None) -> Callable:
    """`(table_row, bias_angle, d_cg) -> (f_p, m_p)`: fins.fin_load then fins.net_fin_load, compiled or not."""
    jit = JIT_ENABLED if jit is None else (bool(jit) and numba is not None)
    if jit not in _NET_FIN_LOAD:
        if jit:
            compiled = {"fin_load": numba.njit(fins.fin_load), "net_fin_load": numba.njit(fins.net_fin_load)}
            _NET_FIN_LOAD[jit] = _compiled(_net_fin_load_of_row, **compiled)
        else:
            _NET_FIN_LOAD[jit] = _net_fin_load_of_row
    return _NET_FIN_LOAD[jit]


_STAGE_INPUTS: dict[bool, Callable] = {}


def stage_inputs_kernel(jit: bool | None = None) -> Callable:
    """realism.fill_stage_inputs, compiled with the actuator and disturbance functions it calls, or not."""
    jit = JIT_ENABLED if jit is None else (bool(jit) and numba is not None)
    if jit not in _STAGE_INPUTS:
        if jit:
            compiled = {
                "lag_knee": numba.njit(actuator.lag_knee),
                "lagged_at": numba.njit(actuator.lagged_at),
                "rate_limited_at": numba.njit(actuator.rate_limited_at),
                "saturated": numba.njit(actuator.saturated),
                "disturbance_load": numba.njit(disturbances.disturbance_load),
                "wave_sine": numba.njit(disturbances.wave_sine),
            }
            _STAGE_INPUTS[jit] = _compiled(realism.fill_stage_inputs, **compiled)
        else:
            _STAGE_INPUTS[jit] = realism.fill_stage_inputs
    return _STAGE_INPUTS[jit]
