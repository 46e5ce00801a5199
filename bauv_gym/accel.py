"""Optional numba compilation of the control step, from the same source functions.

Nothing here restates an equation or a step: every kernel is a numba clone of a function of
``stepping`` / ``integrate`` / ``dynamics`` / ``realism`` / ``task`` / ``fins`` whose global
names (the functions it calls) resolve to their compiled clones. So the single env (one vehicle)
and the vector env (a ``numba.prange`` loop over vehicles, ``stepping.vector_step``) run the very
code the numpy path runs. Without numba, or with ``BAUV_GYM_DISABLE_JIT=1`` in the environment,
the kernels are the plain functions (the vector env then calls ``stepping.batch_step`` on arrays)
and the numbers are the same (tests check).

Threads: the vector kernel runs on numba's thread pool, ``NUMBA_NUM_THREADS`` (default: all
cores) threads; set it before the first import of numba, e.g. ``NUMBA_NUM_THREADS=1``, or call
``numba.set_num_threads(k)`` at run time (k <= NUMBA_NUM_THREADS). Importing this module sets
``OMP_WAIT_POLICY=PASSIVE`` unless it is set (see below). docs/speed.md has the figures.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import inspect
import os
import types
import warnings
from typing import Any, Callable, NamedTuple

import numpy as np

from . import actuator, disturbances, dynamics, fins, integrate, realism, sensors, stepping, task

DISABLE_JIT_ENV_VAR = "BAUV_GYM_DISABLE_JIT"

# numba's OpenMP threads otherwise spin, then sleep, between parallel regions: on a loaded machine a
# region then waits milliseconds for a descheduled thread (measured: 7 ms against 6 us passive).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

try:  # optional extra "fast"
    import numba
    import numba.extending
except ImportError:  # pragma: no cover - exercised by tests/test_vector.py in a subprocess
    numba = None

JIT_ENABLED = numba is not None and os.environ.get(DISABLE_JIT_ENV_VAR, "0").strip().lower() in ("", "0", "false", "no")


def _compiled(func, parallel: bool = False, defaults: tuple | None = None, inline: str = "never", nrt: bool = True, **compiled_globals):
    """numba.njit of `func` with the named globals swapped for their compiled versions.

    numba cannot call a plain Python function from compiled code, so the clone
    shares `func`'s code object and differs only in what names like
    `net_fin_load` resolve to. No caching: a cache keyed on this file would not
    notice an edit to dynamics.py; compilation costs about a second per kernel.
    """
    namespace = dict(func.__globals__, **compiled_globals)
    defaults = func.__defaults__ if defaults is None else defaults
    clone = types.FunctionType(func.__code__, namespace, func.__name__, defaults, func.__closure__)
    return numba.njit(clone, parallel=parallel, inline=inline, _nrt=nrt)


def _unpacker(coefficient_type: type[NamedTuple]):
    """Compiled `array -> coefficient_type(*array)`: numba unboxes a float array far faster than a NamedTuple."""
    fields = ", ".join(f"a[{i}]" for i in range(len(coefficient_type._fields)))
    namespace: dict[str, Any] = {"coefficient_type": coefficient_type}
    exec(f"def unpack(a):\n    return coefficient_type({fields})\n", namespace)  # noqa: S102 - fixed template
    return numba.njit(namespace["unpack"])


def _square():
    """Compiled task.square: libm's pow(x, 2.0) through ctypes (an opaque call LLVM does not fold to x * x), so compiled
    rewards equal the Python ones bit for bit; x * x where no libm is found."""
    name = ctypes.util.find_library("m")
    if name is None:  # pragma: no cover - not on Linux or macOS
        return numba.njit(lambda x: x * x)
    libm_pow = ctypes.CDLL(name).pow
    libm_pow.argtypes, libm_pow.restype = (ctypes.c_double, ctypes.c_double), ctypes.c_double
    return numba.njit(lambda x: libm_pow(x, 2.0))


def _overload(func, implementation):
    """Register `implementation` (argument types -> impl) as numba's inlined overload of `func`, under `func`'s own
    signature (the one numba checks)."""
    arguments = ", ".join(inspect.signature(func).parameters)
    namespace: dict[str, Any] = {"implementation": implementation}
    exec(f"def typer({arguments}):\n    return implementation({arguments})\n", namespace)  # noqa: S102 - fixed template
    numba.extending.overload(func, inline="always")(namespace["typer"])
    return func


def _unrolled(func, component, indexed: tuple[str, ...]):
    """`func` (integrate.add_scaled / rk4_update: `component` of each component, as a tuple) for numba, which cannot
    build a tuple in a loop: an overload that writes the n calls out for the length n of the last indexed argument."""
    params = list(inspect.signature(func).parameters)
    arguments = ", ".join(params)

    def implementation(*arg_types):
        n = arg_types[params.index(indexed[-1])].count
        calls = ", ".join("component(" + ", ".join(f"{p}[{i}]" if p in indexed else p for p in params) + ")" for i in range(n))
        namespace: dict[str, Any] = {"component": component}
        exec(f"def impl({arguments}):\n    return ({calls},)\n", namespace)  # noqa: S102 - fixed template
        return namespace["impl"]

    return _overload(func, implementation)


def _inlined_call(func):
    """`func(f, *args) = f(*args)` (integrate.slope) for numba: an overload that calls the dispatcher `f` as a constant,
    so that it is inlined (a dispatcher passed as an argument is called, not inlined)."""
    params = list(inspect.signature(func).parameters)
    arguments = ", ".join(params)

    def implementation(function_type, *arg_types):
        namespace: dict[str, Any] = {"target": function_type.dispatcher}
        exec(f"def impl({arguments}):\n    return target({', '.join(params[1:])})\n", namespace)  # noqa: S102 - fixed template
        return namespace["impl"]

    return _overload(func, implementation)


_LIBRARY: dict[str, Any] = {}
INLINE = "always"  # numba inlines the library into the kernels (calls with array arguments cost more than the arithmetic)


def _library() -> dict[str, Any]:
    """Every function the step kernels call, compiled once, by the name their callers use."""
    if not _LIBRARY:
        lib = _LIBRARY
        lib["square"] = _square()
        lib["where"] = numba.njit(lambda condition, a, b: a if condition else b)
        # task.step_reward's `xp` for compiled one-vehicle code: scalar functions (as task.ScalarOps for Python floats)
        scalar_ops = types.ModuleType("bauv_gym_scalar_ops")
        scalar_ops.minimum = numba.njit(lambda a, b: np.minimum(a, b), inline=INLINE)
        scalar_ops.maximum = numba.njit(lambda a, b: np.maximum(a, b), inline=INLINE)
        scalar_ops.where = lib["where"]
        scalar_ops.float32 = numba.njit(lambda value: np.float32(value), inline=INLINE)
        for module, names in (
            (fins, ("fin_load", "net_fin_load")),
            (actuator, ("lag_knee", "lagged_at", "rate_limited_at", "saturated")),
            (disturbances, ("disturbance_load", "wave_sine", "current_step")),
            (sensors, ("measured_state",)),
        ):
            for name in names:
                lib[name] = numba.njit(getattr(module, name), inline=INLINE)
        for name in ("stage_state", "rk4_combination", "store"):
            lib[name] = numba.njit(getattr(integrate, name), inline=INLINE)
        lib["slope"] = _inlined_call(integrate.slope)
        lib["add_scaled"] = _unrolled(integrate.add_scaled, lib["stage_state"], ("x", "y"))
        lib["rk4_update"] = _unrolled(integrate.rk4_update, lib["rk4_combination"], ("x", "k1", "k2", "k3", "k4"))
        for module, name in (
            (dynamics, "dive_rates"), (dynamics, "yaw_rates"), (integrate, "rk4_substep"), (integrate, "rk4_advance"),
            (task, "outside_envelope"), (task, "all_finite"), (task, "finite_last_state"), (task, "step_reward"), (task, "end_of_step"),
            (task, "measured"), (task, "observation_entry"), (task, "write_observation"),
            (realism, "vehicle_stage_inputs"), (realism, "fill_stage_inputs"),
            (stepping, "end_fin_load"), (stepping, "nonlinear_step"), (stepping, "hold_update"), (stepping, "linear_step"),
            (stepping, "clipped_command"), (stepping, "step_info"),
        ):  # in call order: each clone sees the compiled versions of what it calls
            defaults = (scalar_ops,) if name in ("step_reward", "observation_entry") else None
            lib[name] = _compiled(getattr(module, name), defaults=defaults, inline=INLINE, **lib)
    return _LIBRARY


RATES = {dynamics.dive_derivatives: "dive_rates", dynamics.yaw_derivatives: "yaw_rates"}


def _jit(jit: bool | None) -> bool:
    return JIT_ENABLED if jit is None else (bool(jit) and numba is not None)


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
        lib = _library()
        rates, nonlinear_step, linear_step, unpack = lib[RATES[derivatives]], lib["nonlinear_step"], lib["linear_step"], _unpacker(coefficient_type)
        reward_params = task.RewardParams
    else:
        rates, nonlinear_step, linear_step = getattr(dynamics, RATES[derivatives]), stepping.nonlinear_step, stepping.linear_step

        def unpack(a):
            return coefficient_type(*a.tolist())

        def reward_params(*values):
            return task.RewardParams(*(float(v) for v in values))

    if model == "nonlinear":

        def step(x, inputs, loads, coefficient_array, envelope, settings, output_index, reference, time, bias_angle):
            p = reward_params(settings[2], settings[3], settings[4], settings[5])
            return nonlinear_step(rates, x, inputs, loads, settings[0], unpack(coefficient_array), envelope, output_index,
                                  reference, time, bias_angle, p, settings[1])

    else:

        def step(x, work, A_d, B_d, D_d, inputs, loads, envelope, settings, output_index, reference, time, bias_angle):
            p = reward_params(settings[2], settings[3], settings[4], settings[5])
            return linear_step(x, work, A_d, B_d, D_d, inputs, loads, envelope, output_index, reference, time, bias_angle, p, settings[1])

    if jit:
        step = numba.njit(step, _nrt=False)  # allocates nothing: no reference counts (they cost more than the arithmetic)
    else:
        plain = step

        def step(*args):
            with np.errstate(over="ignore", invalid="ignore"):  # as compiled code: a vehicle past its envelope may overflow
                return plain(*args)

    _KERNELS[key] = step
    return step


PARALLEL_MIN_VEHICLES = 1024  # below this a step is too short (< ~0.3 ms) to gain from a second thread


def _threaded(func, lib: dict[str, Any], *bound) -> Callable:
    """`func(*bound, x, ...)` (a loop over the vehicles of x (n, N)) compiled twice, on the calling thread and with prange over
    numba's threads, and a caller that takes the second from PARALLEL_MIN_VEHICLES vehicles on with more than one thread.
    nrt=False: no reference counting (each array or settings tuple handed to an inlined function cost atomic increments
    and decrements, about 150 ns a vehicle for the observation alone); the kernels allocate nothing."""
    serial = _bound(_compiled(func, nrt=False, **lib), func, bound)
    parallel = _bound(_compiled(func, parallel=True, nrt=False, prange=numba.prange, **lib), func, bound)

    called: set[int] = set()  # ids of the kernels called before (a dispatcher's `signatures` costs ~20 us, more than a step of 64)

    def step(x, *args):
        kernel = parallel if x.shape[1] >= PARALLEL_MIN_VEHICLES and numba.get_num_threads() > 1 else serial
        if id(kernel) in called:
            return kernel(x, *args)
        with warnings.catch_warnings():  # the first call compiles: numba's note on the bound function, see _bound
            warnings.simplefilter("ignore", numba.core.errors.NumbaExperimentalFeatureWarning)
            result = kernel(x, *args)
        called.add(id(kernel))
        return result

    return step


def _bound(kernel, func, bound: tuple) -> Callable:
    """`kernel` (compiled `func`) with its first len(bound) arguments fixed to `bound` (compiled functions) inside compiled code:
    a dispatcher handed over from Python is typed anew every call (about 7 us, against ~1 us for all the arrays). The
    wrapper hands it on as the same dispatcher type, so `kernel` compiles for the signature a Python caller gives it; numba
    notes ("first-class function type is experimental") that compiled code names a function other than to call it."""
    if not bound:
        return kernel
    params = list(inspect.signature(func).parameters)[len(bound):]
    names = [f"bound_{i}" for i in range(len(bound))]
    namespace: dict[str, Any] = {"kernel": kernel, **dict(zip(names, bound))}
    source = f"def step({', '.join(params)}):\n    return kernel({', '.join(names + params)})\n"
    exec(source, namespace)  # noqa: S102 - fixed template
    return numba.njit(namespace["step"], _nrt=False)


def vector_step_kernel(derivatives, jit: bool | None = None) -> Callable:
    """stepping.vector_step compiled (or stepping.batch_step, the numpy path), the plane's rates bound.

    `step(x, command, step_index, ...)`: the arguments of stepping.vector_step after `rates`. From
    PARALLEL_MIN_VEHICLES vehicles on, and with numba.get_num_threads() > 1, the vehicle loop is a prange
    over numba's threads; smaller batches run the same code on the calling thread.
    """
    jit = _jit(jit)
    key = ("vector", derivatives, jit)
    if key not in _KERNELS:
        rates_name = RATES[derivatives]
        if jit:
            lib = _library()
            step = _threaded(stepping.vector_step, lib, lib[rates_name])
        else:
            rates = getattr(dynamics, rates_name)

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
        step = _threaded(stepping.vector_hold_update, _library()) if jit else stepping.vector_hold_update
        _KERNELS[key] = step
    return _KERNELS[key]


def _net_fin_load_of_row(table_row, bias_angle, d_cg):
    force, moment = fin_load(table_row, bias_angle)
    return net_fin_load(force, moment, d_cg)


fin_load, net_fin_load = fins.fin_load, fins.net_fin_load  # the names _net_fin_load_of_row calls


def net_fin_load_kernel(jit: bool | None = None) -> Callable:
    """`(table_row, bias_angle, d_cg) -> (f_p, m_p)`: fins.fin_load then fins.net_fin_load, compiled or not."""
    jit = _jit(jit)
    key = ("net_fin_load", jit)
    if key not in _KERNELS:
        _KERNELS[key] = _compiled(_net_fin_load_of_row, **_library()) if jit else _net_fin_load_of_row
    return _KERNELS[key]


def stage_inputs_kernel(jit: bool | None = None) -> Callable:
    """realism.fill_stage_inputs, compiled with the actuator and disturbance functions it calls, or not."""
    jit = _jit(jit)
    return _library()["fill_stage_inputs"] if jit else realism.fill_stage_inputs
