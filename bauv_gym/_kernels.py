"""The numba kernels of bauv_gym.accel: module-level functions over the physics modules' own code, cached on disk.

Imported by accel only when the JIT is on (importing this imports numba). Two parts:

Callees. Every physics function a kernel calls is registered with numba as an overload of itself (``_jitable``): numba
resolves a call to a plain Python function through its overload registry, so compiled stepping.nonlinear_step calls
compiled integrate.rk4_advance, each from the one source the numpy path runs, and the physics modules need no numba.
A few callees get an overload of their own where numba would otherwise round or allocate differently from Python:
task.square (libm's pow, not x * x), task.where (a scalar choice), the `xp` of task.step_reward and
task.observation_entry (scalar functions), integrate.add_scaled / rk4_update (numba builds no tuple in a loop).

Entry points. The functions numba compiles, ordinary functions of this module compiled on first call (a single env
compiles its step alone; the vector and realism kernels only where used). numba's cache names an entry by file and
qualified name and keys it by argument types, bytecode and CPU, but not by compile flags, so the serial and the
parallel vector kernels are two functions.

The cache. numba checks a cached entry against the source file of its function only, here this file, while the
physics lives in other files. So every entry is stamped with a hash of all bauv_gym modules this module's code
reaches, through imports, transitively (``source_modules``): an edit to any of them makes every entry stale, and the
next call compiles and overwrites it (no directory per version to clean, no stale kernel after an edit to a callee,
none of numba's mtime pitfalls: the stamp is content). The numba version is in numba's index and the CPU in its key.
The directory is numba's choice: $NUMBA_CACHE_DIR if set, else bauv_gym/__pycache__ if writable, else the user-wide
cache (~/.cache/numba on Linux), so an install in a read-only site-packages caches per user; where none can be
written the kernels compile in each process (no error). NUMBA_CACHE_LOCATOR_CLASSES, if set, replaces these locators.
"""

from __future__ import annotations

import functools
import hashlib
import sys
import types as pytypes

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import caching, cgutils
from numba.core.runtime import rtsys
from numba.cpython.unsafe.tuple import tuple_setitem
from numba.extending import intrinsic, overload
from numba.np.unsafe.ndarray import to_fixed_tuple

from . import actuator, disturbances, dynamics, fins, integrate, realism, sensors, stepping, task
from .params import DiveCoefficients, YawCoefficients

INLINE = "never"  # numba compiles each callee once; LLVM inlines them into the entry points

stepping.prange = numba.prange  # the vector loops: a prange where compiled with parallel=True, range elsewhere (Python too)


# ----- callees ---------------------------------------------------------------------------------------------------------
def _jitable(func):
    """Register `func` with numba as compiled from its own code (numba.extending.register_jitable, inlined)."""
    overload(func, inline=INLINE, strict=False)(lambda *args, **kwargs: func)
    return func


for _func in (
    fins.fin_load, fins.net_fin_load,
    actuator.lag_knee, actuator.lagged_at, actuator.rate_limited_at, actuator.saturated,
    disturbances.disturbance_load, disturbances.wave_sine, disturbances.current_step,
    sensors.measured_state,
    dynamics.dive_rates, dynamics.yaw_rates,
    integrate.rk4_advance, integrate.rk4_substep, integrate.slope, integrate.stage_state, integrate.rk4_combination, integrate.store,
    task.outside_envelope, task.all_finite, task.finite_last_state, task.end_of_step, task.measured, task.write_observation,
    realism.vehicle_stage_inputs, realism.fill_stage_inputs,
    stepping.net_fin_load_at, stepping.end_fin_load, stepping.nonlinear_step, stepping.hold_update, stepping.linear_step,
    stepping.clipped_command, stepping.step_info, stepping.vector_step, stepping.vector_hold_update,
):
    _jitable(_func)


@intrinsic
def _libm_pow(typingctx, x, y):
    """libm's pow(x, y), called as Python calls it: `nobuiltin` keeps LLVM from folding pow(x, 2.0) to x * x, which rounds
    differently in about 1 case in 2000 (a named symbol, not a ctypes pointer, so the kernels stay cacheable)."""
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        pow_fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(double, (double, double)), "pow")
        pow_fn.attributes.add("nobuiltin")
        return builder.call(pow_fn, args)

    return types.float64(types.float64, types.float64), codegen


@overload(task.square, inline=INLINE)
def _square(x):
    return lambda x: _libm_pow(x, 2.0)


@overload(task.where, inline=INLINE)
def _where(condition, a, b):
    if isinstance(condition, types.Boolean):  # one vehicle: a number (numba's np.where makes a 0-d array)
        return lambda condition, a, b: a if condition else b
    return None


# task's `xp` in compiled one-vehicle code: numpy's scalar functions and the scalar where (as task.ScalarOps from Python)
_SCALAR_OPS = pytypes.ModuleType("bauv_gym_scalar_ops")
_SCALAR_OPS.minimum, _SCALAR_OPS.maximum, _SCALAR_OPS.where, _SCALAR_OPS.float32 = np.minimum, np.maximum, task.where, np.float32


def _scalar_ops(xp) -> bool:
    return isinstance(xp, types.Module) and xp.pymod is _SCALAR_OPS


@overload(task.step_reward, inline=INLINE, strict=False)  # (strict: annotations differ)
def _step_reward(error, finite, terminated, bias_angle, time, p, xp=np):
    if _scalar_ops(xp):
        return task.step_reward

    def with_scalar_ops(error, finite, terminated, bias_angle, time, p, xp=np):
        return task.step_reward(error, finite, terminated, bias_angle, time, p, _SCALAR_OPS)

    return with_scalar_ops


@overload(task.observation_entry, inline=INLINE, strict=False)
def _observation_entry(value, low, high, xp=np):
    if _scalar_ops(xp):
        return task.observation_entry

    def with_scalar_ops(value, low, high, xp=np):
        return task.observation_entry(value, low, high, _SCALAR_OPS)

    return with_scalar_ops


@overload(integrate.add_scaled)  # (not inlined by numba: its loop trips an IR check; LLVM inlines it)
def _add_scaled(x, scale, y):
    def impl(x, scale, y):  # integrate.stage_state of each component, into a copy of y (LLVM keeps it in registers)
        out = y
        for i in range(len(y)):
            out = tuple_setitem(out, i, integrate.stage_state(x[i], scale, y[i]))
        return out

    return impl


@overload(integrate.rk4_update)
def _rk4_update(x, h, k1, k2, k3, k4):
    def impl(x, h, k1, k2, k3, k4):  # integrate.rk4_combination of each component
        out = k1
        for i in range(len(k1)):
            out = tuple_setitem(out, i, integrate.rk4_combination(x[i], h, k1[i], k2[i], k3[i], k4[i]))
        return out

    return impl


# ----- the cache -------------------------------------------------------------------------------------------------------
def source_modules() -> dict[str, pytypes.ModuleType]:
    """This module and every bauv_gym module it reaches through the names it and they import (what its kernels may run)."""
    package = __name__.rpartition(".")[0]
    modules: dict[str, pytypes.ModuleType] = {}
    todo = [sys.modules[__name__]]
    while todo:
        module = todo.pop()
        if module.__name__ in modules:
            continue
        modules[module.__name__] = module
        for value in vars(module).values():
            name = value.__name__ if isinstance(value, pytypes.ModuleType) else getattr(value, "__module__", None)
            if isinstance(name, str) and name.startswith(package + ".") and name in sys.modules:
                todo.append(sys.modules[name])
    return dict(sorted(modules.items()))


@functools.cache
def _sources_stamp() -> str:
    """sha256 of the sources of source_modules(), the stamp of every cache entry (read once a process)."""
    digest = hashlib.sha256()
    for name, module in source_modules().items():
        with open(module.__file__, "rb") as source:
            digest.update(name.encode() + b"\0" + source.read() + b"\0")
    return digest.hexdigest()


class _Stamped:
    """A numba cache locator that stamps entries with _sources_stamp instead of the hash of this file alone."""

    def get_source_stamp(self) -> str:
        return _sources_stamp()


class _UserProvided(_Stamped, caching.UserProvidedCacheLocator):
    pass


class _InTree(_Stamped, caching.InTreeCacheLocator):
    pass


class _UserWide(_Stamped, caching.UserWideCacheLocator):
    pass


class _CacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [_UserProvided, _InTree, _UserWide]  # numba's order (without its notebook and zip locators)


class _PackageCache(caching.FunctionCache):
    _impl_class = _CacheImpl

    def load_overload(self, sig, target_context):
        """numba's, without its refresh of the target context first: that imports every numba implementation module
        (and scipy.linalg, for numba's BLAS check), most of the start-up, while a cached kernel is machine code that needs
        none of them but numba's runtime (NRT), started here. Anything that compiles refreshes the contexts itself
        (numba's CompilerBase), as does a first look-up of an implementation."""
        rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


def _njit(**options):
    """numba.njit(**options) with the package's cache (see the module docstring); without one where none can be written."""
    def decorate(func):
        dispatcher = numba.njit(**options)(func)
        try:
            dispatcher._cache = _PackageCache(func)  # what Dispatcher.enable_caching sets, with our locators
        except (RuntimeError, OSError):  # no writable cache directory: compile in each process
            pass
        return dispatcher

    return decorate


# ----- entry points ----------------------------------------------------------------------------------------------------
# _nrt=False where nothing allocates: no reference counts (each array handed to an inlined function cost atomic
# increments and decrements, more than the arithmetic of a step)
N_DIVE, N_YAW = len(DiveCoefficients._fields), len(YawCoefficients._fields)


@_njit(_nrt=False)
def dive_nonlinear_step(x, inputs, loads, coefficient_array, envelope, settings, output_index, reference, time, bias_angle):
    """stepping.nonlinear_step of the dive plane (accel.single_step_kernel has the arguments)."""
    c = DiveCoefficients(*to_fixed_tuple(coefficient_array, N_DIVE))  # numba unboxes an array far faster than a NamedTuple
    p = task.RewardParams(settings[2], settings[3], settings[4], settings[5])
    return stepping.nonlinear_step(dynamics.dive_rates, x, inputs, loads, settings[0], c, envelope, output_index, reference, time,
                                   bias_angle, p, settings[1])


@_njit(_nrt=False)
def yaw_nonlinear_step(x, inputs, loads, coefficient_array, envelope, settings, output_index, reference, time, bias_angle):
    """stepping.nonlinear_step of the yaw plane."""
    c = YawCoefficients(*to_fixed_tuple(coefficient_array, N_YAW))
    p = task.RewardParams(settings[2], settings[3], settings[4], settings[5])
    return stepping.nonlinear_step(dynamics.yaw_rates, x, inputs, loads, settings[0], c, envelope, output_index, reference, time,
                                   bias_angle, p, settings[1])


@_njit(_nrt=False)
def linear_step(x, work, A_d, B_d, D_d, inputs, loads, envelope, settings, output_index, reference, time, bias_angle):
    """stepping.linear_step (either plane)."""
    p = task.RewardParams(settings[2], settings[3], settings[4], settings[5])
    return stepping.linear_step(x, work, A_d, B_d, D_d, inputs, loads, envelope, output_index, reference, time, bias_angle, p,
                                settings[1])


@_njit(_nrt=False)
def dive_vector_step(*args):
    """stepping.vector_step of the dive plane on the calling thread (args: those after `rates`)."""
    stepping.vector_step(dynamics.dive_rates, *args)


@_njit(_nrt=False)
def yaw_vector_step(*args):
    """stepping.vector_step of the yaw plane on the calling thread."""
    stepping.vector_step(dynamics.yaw_rates, *args)


# the vehicle loops on numba's threads: numba parallelises a prange of the function it compiles with parallel=True, not of
# a callee compiled as usual, so these compile stepping's loops themselves with it; no cache of their own (their code is
# part of the entry points', which are cached)
_vector_step_parallel = numba.njit(stepping.vector_step, parallel=True, _nrt=False)
_vector_hold_update_parallel = numba.njit(stepping.vector_hold_update, parallel=True, _nrt=False)


@_njit(_nrt=False)
def dive_vector_step_parallel(*args):
    """dive_vector_step with its vehicle loop on numba's threads."""
    _vector_step_parallel(dynamics.dive_rates, *args)


@_njit(_nrt=False)
def yaw_vector_step_parallel(*args):
    """yaw_vector_step with its vehicle loop on numba's threads."""
    _vector_step_parallel(dynamics.yaw_rates, *args)


@_njit(_nrt=False)
def vector_hold_update(*args):
    """stepping.vector_hold_update on the calling thread."""
    stepping.vector_hold_update(*args)


@_njit(_nrt=False)
def vector_hold_update_parallel(*args):
    """stepping.vector_hold_update on numba's threads."""
    _vector_hold_update_parallel(*args)


@_njit()
def fill_stage_inputs(*args):
    """realism.fill_stage_inputs."""
    realism.fill_stage_inputs(*args)
