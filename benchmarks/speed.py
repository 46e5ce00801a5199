"""Simulation speed, measured side by side in one process, against Gymnasium's Pendulum-v1.

    python -m benchmarks.speed --out results/speed.json          # full run, about 2-4 min on 2 cores
    python -m benchmarks.speed --quick --out results/speed-quick.json      # tiny budget (smoke test)

--out is checked before any measurement; an existing file other than the default results/speed.json
(which `make speed` re-writes) is replaced only with --force.

Measures (all with a fixed action, episodes reset when they end, as a training loop would):
  * single-env steps/s through gym.make: BAUVDive-v0 / BAUVYaw-v0 (nonlinear, linear, the
    nonlinear env on the pure-numpy path, i.e. without numba, and realism="realistic") and Pendulum-v1;
  * native vector env-steps/s at N = 1, 64, 1024, 4096, 16384 (and N = 4096 for yaw, linear, the
    numpy path and realism="realistic" in both planes), on 1 thread and on all of numba's threads
    (NUMBA_NUM_THREADS), the fused step kernel's own rate (the ceiling the env's bookkeeping leaves
    room for), for model="linear" the plant update alone (stepping.vector_hold_update: the ceiling of the exact-LTI
    mode), and SyncVectorEnv of Pendulum-v1 at N = 64;
  * stable-baselines3 PPO frames/s on BAUVDive-v0 and Pendulum-v1 with identical settings;
  * PPO training throughput on BAUVDiveRL-v0: the native SB3 VecEnv (bauv_gym.sb3) at N = 64
    against SubprocVecEnv of 4 envs (agents.train's pipeline), same PPO settings, per batch size
    (agents.throughput.measure: frames/s of `learn` and CPU time per frame, workers included);
  * step cost against the number of RK4 sub-steps (single env and vector env);
  * one rgb_array frame's render time (render_ms_per_frame, the slower plane);
  * time to the first step of a new process (first_step_times), as ratios to a Pendulum-v1 process timed in the same
    rounds: BAUVDive-v0 and make_vec(num_envs=64), with the kernels in numba's disk cache (warm) and with an empty
    cache directory (cold: everything the step runs compiles). Alone:  python -m benchmarks.speed --only first-step
Single-env and PPO rates are the best of `--repeats` interleaved rounds, and vector rates the best
burst of about BURST_S seconds within --vector-seconds, so that load from other processes on a
shared machine hits both sides of a ratio alike. Prints the ratios against the speed targets
(`TARGETS`) and writes everything as JSON (atomically: a temporary file, then os.replace).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np

import bauv_gym
from bauv_gym import accel
from agents import atomic, cli
from benchmarks import docs_section

TARGETS = {
    "single_nonlinear_vs_pendulum": 1.0,  # BAUVDive-v0 steps/s / Pendulum-v1 steps/s
    "single_yaw_nonlinear_vs_pendulum": 1.0,
    "vector_nonlinear_n4096_env_steps_per_s": 3_000_000.0,  # all threads
    "vector_n4096_vs_pendulum_single": 33.0,  # the same, as a ratio to Pendulum-v1's single-env steps/s in this run
    "vector_yaw_n4096_env_steps_per_s": 1_500_000.0,
    "vector_linear_n4096_env_steps_per_s": 20_000_000.0,
    "vector_n16384_vs_n4096": 1.0,  # env-steps/s per env-step, no loss with size
    "ppo_dive_vs_pendulum": 0.9,  # frames/s ratio
    "single_realistic_vs_pendulum": 0.7,  # BAUVDive-v0 realism="realistic" steps/s / Pendulum-v1
    "vector_realistic_vs_default_n4096": 0.7,  # realistic / default vector env-steps/s, dive
    "vector_yaw_realistic_vs_default_n4096": 0.7,
    "ppo_native64_vs_subproc4": 10.0,  # PPO frames/s, native SB3 VecEnv N = 64 / SubprocVecEnv of 4, THROUGHPUT_BATCHES[0]
}

# Upper limits, not targets to reach: a new process's seconds to its first step / a Pendulum-v1 process's (first_step_times)
FIRST_STEP_LIMITS = {
    "first_step_single_warm_vs_pendulum": 3.0,
    "first_step_vector64_warm_vs_pendulum": 5.0,
    "first_step_single_cold_vs_pendulum": 20.0,
    "first_step_vector64_cold_vs_pendulum": 20.0,
}
FIRST_STEP_CODE = {  # each run as `python -c`, a new process: interpreter, imports, make, reset, one step
    "pendulum": "import gymnasium as gym; e = gym.make('Pendulum-v1'); e.reset(seed=0); e.step(e.action_space.sample())",
    "single": "import numpy as np, gymnasium as gym, bauv_gym; e = gym.make('BAUVDive-v0'); e.reset(seed=0); e.step(np.zeros(1, np.float32))",
    "vector64": "import numpy as np, gymnasium as gym, bauv_gym; e = gym.make_vec('BAUVDive-v0', num_envs=64); e.reset(seed=0); "
                "e.step(np.zeros((64, 1), np.float32))",
}
ONLY = ("", "first-step")  # --only: every section, or the first-step rows alone

# PPO throughput row: settings shared by both pipelines; the target is read at the first batch size, and
# the second is agents.train's. n_steps is per env, so the native buffer holds 16x the samples of SubprocVecEnv's and
# both take the same gradient steps per frame (n_epochs / batch_size), i.e. the update costs the same per frame.
# n_steps 512 (agents.train: 1024; the per-frame costs do not depend on it) halves the timed runs; most of the row's
# time is SubprocVecEnv's workers starting, outside the timing (each imports torch and builds its kernels).
THROUGHPUT_SETTINGS = {"n_steps": 512, "n_epochs": 10, "iterations": 1, "native_envs": 64, "baseline_envs": 4}
THROUGHPUT_BATCHES = (2048, 256)


@dataclass(frozen=True)
class Args:
    out: str = "results/speed.json"
    quick: bool = False  # tiny budget: checks the script, the figures mean little
    seed: int = 0
    repeats: int = 3  # interleaved rounds; the best of each is kept
    single_steps: int = 20_000  # steps per single-env round
    vector_seconds: float = 0.6  # stepping time per vector-env size
    ppo_timesteps: int = 8192
    force: bool = False  # replace an existing --out other than the default results/speed.json
    write_docs: bool = False  # write the figures table into DOCS_FILE (between its speed markers)
    docs_root: str = "."  # the repository root DOCS_FILE is under (tests point it at a copy)
    only: str = ""  # "first-step": the time-to-first-step rows alone (a minute or two)

    @classmethod
    def parse(cls, argv: list[str] | None = None) -> "Args":
        parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
        for field in dataclasses.fields(cls):
            flag = f"--{field.name.replace('_', '-')}"
            if field.type in (bool, "bool"):
                parser.add_argument(flag, action="store_true")
            else:
                kind = ARG_TYPES.get(field.name, str)
                parser.add_argument(flag, type=kind, default=field.default)
        args = cls(**vars(parser.parse_args(argv)))
        cli.check_out_file(parser, args.out, args.force, default=cls.out)
        if args.quick:
            args = dataclasses.replace(args, repeats=1, single_steps=300, vector_seconds=0.02, ppo_timesteps=256)
        return args

    @property
    def throughput(self) -> tuple[dict[str, int], tuple[int, ...]]:
        """(PPO settings, batch sizes) of the throughput row; --quick: 8 steps per env, batches of 32 and 16."""
        if self.quick:
            return dict(THROUGHPUT_SETTINGS, n_steps=8), (32, 16)
        return THROUGHPUT_SETTINGS, THROUGHPUT_BATCHES


ARG_TYPES = {  # every numeric argument with its valid range, checked before any measurement
    "seed": cli.number(0, 2**31 - 1, integer=True),
    "repeats": cli.number(1, integer=True),
    "single_steps": cli.number(1, integer=True),
    "vector_seconds": cli.number(0, low_open=True),
    "ppo_timesteps": cli.number(1, integer=True),
    "only": lambda value: _choice(value, ONLY),
}


def _choice(value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise argparse.ArgumentTypeError(f"{value!r} is not one of {choices}")
    return value


# ----- measurements ---------------------------------------------------------------------
def _timed_steps(env, action, steps: int) -> tuple[float, int]:
    """Steps/s of `env` (single or vector) under a fixed action; resets single envs when episodes end."""
    episodes = 0
    vector = isinstance(env.unwrapped, gym.vector.VectorEnv) or hasattr(env, "num_envs")
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if not vector and (terminated or truncated):
            env.reset()
            episodes += 1
    return steps / (time.perf_counter() - start), episodes


def _single_env(env_id: str, numpy_path: bool = False, **kwargs):
    env = gym.make(env_id, **kwargs)
    if numpy_path:  # the pure-numpy reference path of the same functions
        env.unwrapped._use_kernels(jit=False)
    return env


class _KernelClock:
    """Wraps a vector env's step kernel and adds up the time spent inside it (the fused physics alone)."""

    def __init__(self, kernel):
        self.kernel, self.seconds = kernel, 0.0

    def __call__(self, *args):
        start = time.perf_counter()
        self.kernel(*args)
        self.seconds += time.perf_counter() - start


def single_env_rates(args: Args) -> dict[str, Any]:
    configs: dict[str, Callable[[], Any]] = {
        "Pendulum-v1": lambda: gym.make("Pendulum-v1"),
        "BAUVDive-v0": lambda: _single_env("BAUVDive-v0"),
        "BAUVYaw-v0": lambda: _single_env("BAUVYaw-v0"),
        "BAUVDive-v0 linear": lambda: _single_env("BAUVDive-v0", model="linear"),
        "BAUVYaw-v0 linear": lambda: _single_env("BAUVYaw-v0", model="linear"),
        "BAUVDive-v0 numpy path": lambda: _single_env("BAUVDive-v0", numpy_path=True),
        "BAUVDive-v0 realistic": lambda: _single_env("BAUVDive-v0", realism="realistic"),
        "BAUVYaw-v0 realistic": lambda: _single_env("BAUVYaw-v0", realism="realistic"),
    }
    envs = {}
    for name, make in configs.items():
        env = make()
        env.reset(seed=args.seed)
        action = np.zeros(env.action_space.shape, dtype=np.float32)
        env.step(action)  # compiles the kernel on first use
        envs[name] = (env, action)
    best = {name: 0.0 for name in configs}
    episodes = {name: 0 for name in configs}
    for _ in range(args.repeats):  # interleaved: the same load hits every config
        for name, (env, action) in envs.items():
            steps = args.single_steps if "numpy" not in name else max(args.single_steps // 10, 50)
            rate, ends = _timed_steps(env, action, steps)
            best[name] = max(best[name], rate)
            episodes[name] += ends
    return {"steps_per_s": best, "episodes_ended": episodes, "action": 0.0}


def vector_rate(env_id: str, num_envs: int, seconds: float, seed: int, numpy_path: bool = False, **kwargs) -> dict[str, float]:
    env = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    start = time.perf_counter()
    env.reset(seed=seed)
    reset_s = time.perf_counter() - start
    base = env.unwrapped
    if numpy_path:
        base._step_kernel = accel.vector_step_kernel(base.template.spec_plane.derivatives, jit=False)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    env.step(action)
    start = time.perf_counter()
    probe = 0
    while time.perf_counter() - start < min(seconds / 5, 0.2) or probe < 2:  # size the timed run
        env.step(action)
        probe += 1
    per_step = (time.perf_counter() - start) / probe
    burst = max(2, int(BURST_S / per_step))  # the best burst of about BURST_S, as the single env's best round: load from
    rounds = max(3, int(seconds / (burst * per_step)))  # other processes on a shared machine lowers some bursts, not all
    clock = base._step_kernel = _KernelClock(base._step_kernel)
    best, best_kernel = 0.0, 0.0
    for _ in range(rounds):
        clock.seconds = 0.0
        rate, _ = _timed_steps(env, action, burst)
        best, best_kernel = max(best, rate * num_envs), max(best_kernel, burst * num_envs / clock.seconds)
    result = {"env_steps_per_s": best, "kernel_env_steps_per_s": best_kernel, "steps": rounds * burst, "burst_steps": burst, "reset_s": reset_s}
    if kwargs.get("model") == "linear":
        result["hold_update_env_steps_per_s"] = hold_update_rate(base, rounds, burst, jit=False if numpy_path else None)
    env.close()
    return result


def hold_update_rate(base, rounds: int, burst: int, jit: bool | None = None) -> float:
    """model="linear": env-steps/s of the plant update alone (stepping.vector_hold_update, eq. 6.4 for every vehicle, the
    phase column turning as in the env) on the vector env's own arrays, best burst: the ceiling the rest of the step
    (stage inputs, reward, termination, observation, info, bookkeeping) leaves."""
    hold = accel.hold_update_kernel(jit)
    x, beta, periods = base._x.copy(), np.zeros(base.num_envs), base._B_table.shape[0]
    arrays = (base._A_d, base._B_table, base._D_table)
    hold(x, *arrays, 0, beta, *base._scratch[1:])  # compiles on first use
    best = 0.0
    for _ in range(rounds):
        start = time.perf_counter()
        for k in range(burst):
            hold(x, *arrays, k % periods, beta, *base._scratch[1:])
        best = max(best, burst * base.num_envs / (time.perf_counter() - start))
    return best


BURST_S = 0.05  # seconds per timed burst of a vector env


def _threads() -> tuple[int, ...]:
    """1 and all of numba's threads (NUMBA_NUM_THREADS), or (1,) without numba."""
    if not accel.JIT_ENABLED:
        return (1,)
    import numba

    return tuple(sorted({1, numba.config.NUMBA_NUM_THREADS}))


def _set_threads(count: int) -> None:
    if accel.JIT_ENABLED:
        import numba

        numba.set_num_threads(count)


def vector_rates(args: Args) -> dict[str, Any]:
    """Per thread count (1, then all): "BAUVDive-v0" by N and the N = 4096 variants in "extra"; the top-level
    "BAUVDive-v0" and "extra" are the all-threads figures."""
    sizes = (1, 64, 1024, 4096, 16384) if not args.quick else (1, 64)
    big = 4096 if not args.quick else 64
    variants = {
        f"BAUVYaw-v0 N={big}": ("BAUVYaw-v0", {}),
        f"BAUVDive-v0 realistic N={big}": ("BAUVDive-v0", {"realism": "realistic"}),
        f"BAUVYaw-v0 realistic N={big}": ("BAUVYaw-v0", {"realism": "realistic"}),
        f"BAUVDive-v0 linear N={big}": ("BAUVDive-v0", {"model": "linear"}),
        f"BAUVYaw-v0 linear N={big}": ("BAUVYaw-v0", {"model": "linear"}),
    }
    by_threads: dict[str, Any] = {}
    threads = _threads()
    try:
        for count in threads:
            _set_threads(count)
            run: dict[str, Any] = {"BAUVDive-v0": {}, "extra": {}}
            for n in sizes:
                run["BAUVDive-v0"][str(n)] = vector_rate("BAUVDive-v0", n, args.vector_seconds, args.seed)
            for name, (env_id, kwargs) in variants.items():
                run["extra"][name] = vector_rate(env_id, big, args.vector_seconds, args.seed, **kwargs)
            by_threads[str(count)] = run
    finally:
        _set_threads(threads[-1])
    out: dict[str, Any] = {"BAUVDive-v0": by_threads[str(threads[-1])]["BAUVDive-v0"], "extra": dict(by_threads[str(threads[-1])]["extra"]),
                           "by_threads": by_threads, "threads": list(threads)}
    out["extra"][f"BAUVDive-v0 numpy path N={big}"] = vector_rate("BAUVDive-v0", big, args.vector_seconds, args.seed, numpy_path=True)
    pendulum = gym.make_vec("Pendulum-v1", num_envs=64, vectorization_mode="sync")
    pendulum.reset(seed=args.seed)
    action = np.zeros(pendulum.action_space.shape, dtype=np.float32)
    pendulum.step(action)
    rate, _ = _timed_steps(pendulum, action, max(3, int(args.vector_seconds * 1500)))
    out["Pendulum-v1 SyncVectorEnv N=64"] = {"env_steps_per_s": rate * 64}
    return out


def substep_costs(args: Args) -> dict[str, Any]:
    counts = (1, 2, 4, 8, 16) if not args.quick else (1, 4)
    single, vector = {}, {}
    big = 1024 if not args.quick else 16
    for substeps in counts:
        env = _single_env("BAUVDive-v0", substeps=substeps)
        env.reset(seed=args.seed)
        action = np.zeros(1, dtype=np.float32)
        env.step(action)
        rate = max(_timed_steps(env, action, max(args.single_steps // 4, 50))[0] for _ in range(args.repeats))
        single[str(substeps)] = {"us_per_step": 1e6 / rate}
        result = vector_rate("BAUVDive-v0", big, args.vector_seconds / 2, args.seed, substeps=substeps)
        vector[str(substeps)] = {"us_per_env_step": 1e6 / result["env_steps_per_s"]}
    return {"single_env": single, f"vector_N={big}": vector}


def _ppo_frames_per_s(env_id: str, timesteps: int, settings: dict[str, Any], seed: int) -> float:
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", gym.make(env_id), seed=seed, **settings)
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    return model.num_timesteps / (time.perf_counter() - start)


def ppo_rates(args: Args) -> dict[str, Any]:
    """PPO frames/s, identical settings on both envs, interleaved rounds, best of each.

    torch runs on one thread: on a small shared machine two intra-op threads stall whenever one
    is descheduled, which makes the figure measure the neighbours rather than the env.
    """
    import torch

    settings = dict(n_steps=1024 if not args.quick else 128, batch_size=64, n_epochs=10, learning_rate=3e-4, device="cpu", verbose=0)
    env_ids = ("BAUVDive-v0", "Pendulum-v1")
    threads_before = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    try:
        for env_id in env_ids:  # torch's first-call set-up and the env kernels' compilation stay outside the timed runs
            _ppo_frames_per_s(env_id, 64, dict(settings, n_steps=64), args.seed)
        best = {env_id: 0.0 for env_id in env_ids}
        for _ in range(max(1, args.repeats - 1)):
            for env_id in env_ids:
                best[env_id] = max(best[env_id], _ppo_frames_per_s(env_id, args.ppo_timesteps, settings, args.seed))
    finally:
        torch.set_num_threads(threads_before)
    return {"frames_per_s": best, "timesteps": args.ppo_timesteps, "settings": settings, "torch_threads": 1}


def ppo_throughput(args: Args) -> dict[str, Any]:
    """PPO frames/s on BAUVDiveRL-v0, native SB3 VecEnv at N = 64 against SubprocVecEnv of 4 (agents.throughput.measure),
    the same PPO settings per batch size, native then SubprocVecEnv for each (interleaved: load hits both alike). Fresh
    models; the two VecEnvs are made once (the workers build their kernels outside the timing). One torch thread."""
    import torch

    from agents import throughput

    settings, batches = args.throughput
    base = throughput.Args(env_id="BAUVDiveRL-v0", seed=args.seed, **settings)
    threads_before = torch.get_num_threads()
    venvs = {}
    try:
        for pipeline in ("native", "subproc"):
            venvs[pipeline] = throughput.make_venv(pipeline, base)
        by_batch = {}
        for batch in batches:
            run = dataclasses.replace(base, batch_size=batch)
            rows = [throughput.measure(pipeline, run, venv=venv) for pipeline, venv in venvs.items()]
            by_batch[str(batch)] = {"rows": rows, **throughput.ratios(rows)}
    finally:
        for venv in venvs.values():
            venv.close()
        torch.set_num_threads(threads_before)
    return {"env_id": base.env_id, "settings": settings, "batches": list(batches), "by_batch": by_batch, "torch_threads": 1}


def _process_seconds(code: str, cache_dir: str) -> float:
    """Wall seconds of `python -c code` with NUMBA_CACHE_DIR=cache_dir (where bauv_gym's kernels are cached)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_CACHE_DIR=cache_dir), check=True, capture_output=True)
    return time.perf_counter() - start


def first_step_times(args: Args) -> dict[str, Any]:
    """Seconds of a new process to its first step (FIRST_STEP_CODE), best of --repeats interleaved rounds, and their
    ratios to the Pendulum-v1 process's. warm: a cache directory the kernels were compiled into once before the rounds;
    cold: a new empty one for each process, so it compiles every kernel its step runs."""
    seconds: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as root:
        warm = os.path.join(root, "warm")
        for name in ("single", "vector64"):
            _process_seconds(FIRST_STEP_CODE[name], warm)
        for round_ in range(args.repeats):  # interleaved: the same load hits every row
            for name, code in FIRST_STEP_CODE.items():
                caches = {"": warm} if name == "pendulum" else {" warm": warm, " cold": os.path.join(root, f"cold-{round_}-{name}")}
                for cache, folder in caches.items():
                    seconds[name + cache] = min(seconds.get(name + cache, math.inf), _process_seconds(code, folder))
    pendulum = seconds["pendulum"]
    ratios = {f"first_step_{name.replace(' ', '_')}_vs_pendulum": value / pendulum for name, value in seconds.items() if name != "pendulum"}
    limits = {name: {"limit": limit, "measured": ratios[name], "met": ratios[name] <= limit} for name, limit in FIRST_STEP_LIMITS.items()}
    return {"seconds": seconds, "ratios": ratios, "limits": limits, "code": FIRST_STEP_CODE, "numba_jit": accel.JIT_ENABLED}


def _print_first_step(first: dict[str, Any]) -> None:
    print(f"time to first step, a new process, best of the rounds (Pendulum-v1: {first['seconds']['pendulum']:.2f} s):")
    for name, row in first["limits"].items():
        label = name.removeprefix("first_step_").removesuffix("_vs_pendulum").replace("_", " ")
        print(f"  {label:<16} {first['seconds'][label]:6.2f} s  {row['measured']:6.2f}x Pendulum   limit <= {row['limit']}: "
              f"{'met' if row['met'] else 'NOT met'}")


# ----- report -------------------------------------------------------------------------------
def render_ms_per_frame(frames: int, seed: int) -> float:
    """Median wall ms of one rgb_array render() mid-episode, the slower of the two planes."""
    medians = []
    for env_id in ("BAUVDive-v0", "BAUVYaw-v0"):
        env = gym.make(env_id, render_mode="rgb_array")
        env.reset(seed=seed)
        for _ in range(256):  # two seconds of history for the dive trail
            env.step(np.zeros(1, dtype=np.float32))
        times = []
        for _ in range(frames):
            start = time.perf_counter()
            env.render()
            times.append(time.perf_counter() - start)
        medians.append(1e3 * float(np.median(times)))
    return max(medians)


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _machine(load_start: tuple[float, float, float]) -> dict[str, Any]:
    return {"platform": platform.platform(), "python": platform.python_version(), "cpus": os.cpu_count(),
            "numpy": np.__version__, "gymnasium": gym.__version__, "bauv_gym": bauv_gym.__version__,
            "numba_jit": accel.JIT_ENABLED,
            "thread_env": {k: os.environ.get(k) for k in ("NUMBA_NUM_THREADS", "OMP_WAIT_POLICY", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")},
            "load_average_start": load_start, "load_average_end": os.getloadavg()}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = Args.parse(argv)
    started = time.perf_counter()
    load_start = os.getloadavg()  # other processes' load moves absolute figures; the ratios less
    sections: dict[str, float] = {}

    def timed(name: str, fn: Callable[[Args], dict[str, Any]]) -> dict[str, Any]:
        start = time.perf_counter()
        result = fn(args)
        sections[name] = time.perf_counter() - start
        print(f"[{name}: {sections[name]:.0f} s]", flush=True)
        return result

    if args.only == "first-step":
        first = timed("first_step", first_step_times)
        payload = {"command": "python -m benchmarks.speed " + " ".join(sys.argv[1:] if argv is None else argv),
                   "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "args": dataclasses.asdict(args),
                   "git_commit": _git_commit(), "machine": _machine(load_start), "first_step": first, "section_s": sections,
                   "wall_s": time.perf_counter() - started}
        atomic.write_json(args.out, payload)
        _print_first_step(first)
        return payload
    single = timed("single_env", single_env_rates)
    vector = timed("vector_env", vector_rates)
    substeps = timed("substeps", substep_costs)
    ppo = timed("ppo", ppo_rates)
    throughput = timed("ppo_throughput", ppo_throughput)
    first = timed("first_step", first_step_times)
    first_batch = throughput["by_batch"][str(throughput["batches"][0])]
    rates = single["steps_per_s"]
    big = "4096" if not args.quick else "64"
    ratios = {
        "single_nonlinear_vs_pendulum": rates["BAUVDive-v0"] / rates["Pendulum-v1"],
        "single_yaw_nonlinear_vs_pendulum": rates["BAUVYaw-v0"] / rates["Pendulum-v1"],
        "single_linear_vs_pendulum": rates["BAUVDive-v0 linear"] / rates["Pendulum-v1"],
        "single_numba_vs_numpy_path": rates["BAUVDive-v0"] / rates["BAUVDive-v0 numpy path"] if accel.JIT_ENABLED else None,
        "vector_nonlinear_n4096_env_steps_per_s": vector["BAUVDive-v0"][big]["env_steps_per_s"],
        "vector_n4096_vs_pendulum_single": vector["BAUVDive-v0"][big]["env_steps_per_s"] / rates["Pendulum-v1"],
        "vector_yaw_n4096_env_steps_per_s": vector["extra"][f"BAUVYaw-v0 N={big}"]["env_steps_per_s"],
        "vector_linear_n4096_env_steps_per_s": vector["extra"][f"BAUVDive-v0 linear N={big}"]["env_steps_per_s"],
        "vector_n16384_vs_n4096": (vector["BAUVDive-v0"][max(vector["BAUVDive-v0"], key=int)]["env_steps_per_s"]
                                   / vector["BAUVDive-v0"][big]["env_steps_per_s"]),
        "vector_n4096_vs_fused_kernel": vector["BAUVDive-v0"][big]["env_steps_per_s"] / vector["BAUVDive-v0"][big]["kernel_env_steps_per_s"],
        "vector_linear_vs_hold_update": vector["extra"][f"BAUVDive-v0 linear N={big}"]["env_steps_per_s"]
        / vector["extra"][f"BAUVDive-v0 linear N={big}"]["hold_update_env_steps_per_s"],
        "vector_n4096_vs_pendulum_sync_n64": vector["BAUVDive-v0"][big]["env_steps_per_s"] / vector["Pendulum-v1 SyncVectorEnv N=64"]["env_steps_per_s"],
        "ppo_dive_vs_pendulum": ppo["frames_per_s"]["BAUVDive-v0"] / ppo["frames_per_s"]["Pendulum-v1"],
        "single_realistic_vs_pendulum": rates["BAUVDive-v0 realistic"] / rates["Pendulum-v1"],
        "single_yaw_realistic_vs_pendulum": rates["BAUVYaw-v0 realistic"] / rates["Pendulum-v1"],
        "vector_realistic_vs_default_n4096": vector["extra"][f"BAUVDive-v0 realistic N={big}"]["env_steps_per_s"]
        / vector["BAUVDive-v0"][big]["env_steps_per_s"],
        "vector_yaw_realistic_vs_default_n4096": vector["extra"][f"BAUVYaw-v0 realistic N={big}"]["env_steps_per_s"]
        / vector["extra"][f"BAUVYaw-v0 N={big}"]["env_steps_per_s"],
        "ppo_native64_vs_subproc4": first_batch["native_vs_subproc"],
        "ppo_native64_vs_subproc4_cpu": first_batch["native_vs_subproc_cpu"],  # SubprocVecEnv's CPU s per frame / native's
        "render_ms_per_frame": render_ms_per_frame(10 if args.quick else 100, args.seed),
        **first["ratios"],
    }
    payload = {
        "command": "python -m benchmarks.speed " + " ".join(sys.argv[1:] if argv is None else argv),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "args": dataclasses.asdict(args),
        "git_commit": _git_commit(),
        "machine": _machine(load_start),
        "single_env": single,
        "vector_env": vector,
        "substeps": substeps,
        "ppo": ppo,
        "ppo_throughput": throughput,
        "first_step": first,
        "ratios": ratios,
        "targets": {name: {"target": target, "measured": ratios[name], "met": ratios[name] >= target} for name, target in TARGETS.items()},
        "section_s": sections,
        "wall_s": time.perf_counter() - started,
    }
    atomic.write_json(args.out, payload)
    _print_report(payload, big)
    if args.write_docs:
        table = docs_table(payload, big)
        docs_section.write_section(os.path.join(args.docs_root, DOCS_FILE), DOCS_BEGIN, DOCS_END, table)
    return payload


DOCS_FILE = "docs/results/speed.md"  # --write-docs: the figures table, between the markers below
DOCS_BEGIN = "<!-- speed:begin (written by python -m benchmarks.speed --write-docs) -->"
DOCS_END = "<!-- speed:end -->"


def docs_table(p: dict[str, Any], big: str) -> str:
    """The figures table of DOCS_FILE, from one run's payload, stamped."""
    rates, vector, ratios = p["single_env"]["steps_per_s"], p["vector_env"], p["ratios"]
    pendulum = rates["Pendulum-v1"]
    load = p["machine"]["load_average_start"][0], p["machine"]["load_average_end"][0]

    def target(name: str) -> str:
        t = p["targets"].get(name)
        return "" if t is None else f">= {t['target']:,}: {'met' if t['met'] else '**not met**'}"

    def x(name: str) -> str:
        return f"{rates[name]:,.0f} steps/s = {rates[name] / pendulum:.2f}x"

    threads = vector["threads"]
    runs = [vector["by_threads"][str(count)] for count in threads]
    per_thread = " / ".join(str(count) for count in threads)

    def v(name: str, key: str = "env_steps_per_s") -> str:  # a variant at N = big, per thread count
        return " / ".join(f"{(run['BAUVDive-v0'][big] if name == 'dive' else run['extra'][name])[key]:,.0f}" for run in runs)

    rows = [
        ("single env `BAUVDive-v0` through `gym.make`, fixed action", f"{x('BAUVDive-v0')} `Pendulum-v1` ({pendulum:,.0f})",
         target("single_nonlinear_vs_pendulum")),
        ("single env `BAUVYaw-v0`", x("BAUVYaw-v0"), target("single_yaw_nonlinear_vs_pendulum")),
        ("single env `model=\"linear\"` (dive / yaw)", f"{x('BAUVDive-v0 linear')} / {x('BAUVYaw-v0 linear')}", ""),
        ("single env `BAUVDive-v0` without numba (numpy path)", f"{x('BAUVDive-v0 numpy path')}", ""),
        ("single env `realism=\"realistic\"` (dive / yaw)", f"{x('BAUVDive-v0 realistic')} / {x('BAUVYaw-v0 realistic')}",
         target("single_realistic_vs_pendulum")),
        (f"vector env `BAUVDive-v0`, N = {big}, {per_thread} threads",
         f"{v('dive')} env-steps/s = {ratios['vector_n4096_vs_pendulum_single']:.1f}x `Pendulum-v1` single",
         target("vector_nonlinear_n4096_env_steps_per_s") + "; " + target("vector_n4096_vs_pendulum_single")),
        ("vector env `BAUVDive-v0`, N = " + " / ".join(vector["BAUVDive-v0"]) + f", {threads[-1]} threads",
         " / ".join(f"{r['env_steps_per_s']:,.0f}" for r in vector["BAUVDive-v0"].values()) + " env-steps/s",
         target("vector_n16384_vs_n4096").replace(">=", "largest N / N = " + big + " >=")),
        (f"vector env `BAUVYaw-v0`, N = {big}, {per_thread} threads", f"{v(f'BAUVYaw-v0 N={big}')} env-steps/s",
         target("vector_yaw_n4096_env_steps_per_s")),
        (f"vector env `realism=\"realistic\"`, N = {big} (dive / yaw), {threads[-1]} threads",
         f"{ratios['vector_realistic_vs_default_n4096']:.2f}x / {ratios['vector_yaw_realistic_vs_default_n4096']:.2f}x the default",
         f"dive {target('vector_realistic_vs_default_n4096')}; yaw {target('vector_yaw_realistic_vs_default_n4096')}"),
        (f"vector env `model=\"linear\"`, N = {big}, dive / yaw, {per_thread} threads",
         f"{v(f'BAUVDive-v0 linear N={big}')} / {v(f'BAUVYaw-v0 linear N={big}')} env-steps/s; the plant update alone "
         f"(`stepping.vector_hold_update`) {v(f'BAUVDive-v0 linear N={big}', 'hold_update_env_steps_per_s')} / "
         f"{v(f'BAUVYaw-v0 linear N={big}', 'hold_update_env_steps_per_s')}", target("vector_linear_n4096_env_steps_per_s")),
        (f"fused step kernel alone (`stepping.vector_step`), dive N = {big}, {per_thread} threads",
         f"{v('dive', 'kernel_env_steps_per_s')} env-steps/s; the env reaches {ratios['vector_n4096_vs_fused_kernel']:.2f}x of it", ""),
        ("`SyncVectorEnv` of `Pendulum-v1`, N = 64", f"{vector['Pendulum-v1 SyncVectorEnv N=64']['env_steps_per_s']:,.0f} env-steps/s", ""),
        (f"SB3 PPO, {p['ppo']['timesteps']} steps, identical settings, 1 torch thread",
         f"{ratios['ppo_dive_vs_pendulum']:.2f}x `Pendulum-v1`'s frames/s", target("ppo_dive_vs_pendulum")),
        _throughput_row(p["ppo_throughput"], target("ppo_native64_vs_subproc4")),
    ]
    head = (f"Commit `{p['git_commit'][:7]}`, {p['date']}, `{p['command']}`: wall {p['wall_s']:.0f} s, "
            f"{p['machine']['cpus']} cpus, load average {load[0]:.1f} -> {load[1]:.1f}, numba {p['machine']['numba_jit']}"
            + (" (--quick: a tiny budget; these figures only show that the script runs)" if p["args"]["quick"] else "") + ".\n\n")
    lines = ["| what | measured | target |", "|---|---|---|"] + [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return head + "\n".join(lines) + "\n"


def _throughput_cells(t: dict[str, Any]) -> list[tuple[int, dict[str, Any], dict[str, Any], dict[str, Any]]]:
    """(batch size, native row, SubprocVecEnv row, ratios) of the PPO throughput measurement, in its order."""
    out = []
    for batch in t["batches"]:
        entry = t["by_batch"][str(batch)]
        native, subproc = (next(r for r in entry["rows"] if r["pipeline"] == name) for name in ("native", "subproc"))
        out.append((batch, native, subproc, entry))
    return out


def _throughput_row(t: dict[str, Any], target: str) -> tuple[str, str, str]:
    s = t["settings"]
    cells = _throughput_cells(t)
    what = (f"SB3 PPO `{t['env_id']}`, native VecEnv N = {s['native_envs']} vs `SubprocVecEnv` of {s['baseline_envs']}, same PPO "
            f"settings (n_steps {s['n_steps']}, n_epochs {s['n_epochs']}, batch " + " / ".join(str(b) for b, *_ in cells)
            + f"; {s['iterations']} rollout/update cycle, fresh models), {t['torch_threads']} torch thread")
    measured = "; ".join(f"batch {b}: {n['frames_per_s']:,.0f} vs {sp['frames_per_s']:,.0f} frames/s = {r['native_vs_subproc']:.1f}x "
                         f"(CPU s per frame, workers included: {r['native_vs_subproc_cpu']:.1f}x)" for b, n, sp, r in cells)
    return what, measured, f"batch {cells[0][0]}: {target}"


def _print_report(p: dict[str, Any], big: str) -> None:
    load = p["machine"]["load_average_start"][0], p["machine"]["load_average_end"][0]
    print(f"numba jit: {p['machine']['numba_jit']}   cpus: {p['machine']['cpus']}   wall: {p['wall_s']:.0f} s   "
          f"load average {load[0]:.1f} -> {load[1]:.1f}")
    if p["args"]["quick"]:
        print(f"--quick: tiny budget, largest vector N = {big}; these figures only show that the script runs")
    print("single env, steps/s (gym.make, fixed action):")
    for name, rate in p["single_env"]["steps_per_s"].items():
        print(f"  {name:<24} {rate:>12,.0f}   {rate / p['single_env']['steps_per_s']['Pendulum-v1']:.2f}x Pendulum")
    vector = p["vector_env"]
    threads = vector["threads"]
    print("vector env, env-steps/s (the fused kernel alone in brackets), threads: " + " / ".join(map(str, threads)))
    runs = [vector["by_threads"][str(count)] for count in threads]
    for n in vector["BAUVDive-v0"]:
        cells = "  ".join(f"{run['BAUVDive-v0'][n]['env_steps_per_s']:>12,.0f} ({run['BAUVDive-v0'][n]['kernel_env_steps_per_s']:>12,.0f})" for run in runs)
        print(f"  BAUVDive-v0 N={n:<6} {cells}")
    for name in runs[0]["extra"]:
        cells = "  ".join(f"{run['extra'][name]['env_steps_per_s']:>12,.0f} ({run['extra'][name]['kernel_env_steps_per_s']:>12,.0f})" for run in runs)
        print(f"  {name:<24} {cells}")
        if "hold_update_env_steps_per_s" in runs[0]["extra"][name]:
            cells = "  ".join(f"{run['extra'][name]['hold_update_env_steps_per_s']:>12,.0f}" + " " * 15 for run in runs)
            print(f"  {'  plant update alone':<24} {cells}")
    for name, r in vector["extra"].items():
        if name not in runs[0]["extra"]:
            print(f"  {name:<24} {r['env_steps_per_s']:>12,.0f}")
    print(f"  Pendulum-v1 SyncVectorEnv N=64 {p['vector_env']['Pendulum-v1 SyncVectorEnv N=64']['env_steps_per_s']:>9,.0f}")
    print("step cost vs RK4 sub-steps:")
    vec_key = next(k for k in p["substeps"] if k.startswith("vector"))
    for s, r in p["substeps"]["single_env"].items():
        print(f"  substeps={s:<3} single {r['us_per_step']:7.1f} us/step   {vec_key} {p['substeps'][vec_key][s]['us_per_env_step']:6.3f} us/env-step")
    print(f"PPO frames/s ({p['ppo']['timesteps']} steps, identical settings, 1 torch thread): "
          + ", ".join(f"{k} {v:,.0f}" for k, v in p["ppo"]["frames_per_s"].items()))
    t = p["ppo_throughput"]
    print(f"PPO throughput on {t['env_id']} ({', '.join(f'{k} {v}' for k, v in t['settings'].items())}, 1 torch thread):")
    for batch, native, subproc, r in _throughput_cells(t):
        print(f"  batch {batch:<5} native {native['frames_per_s']:>9,.0f} frames/s ({native['cpu_us_per_frame']:,.0f} us CPU/frame), "
              f"SubprocVecEnv {subproc['frames_per_s']:>7,.0f} ({subproc['cpu_us_per_frame']:,.0f}): "
              f"{r['native_vs_subproc']:.1f}x frames/s, {r['native_vs_subproc_cpu']:.1f}x CPU per frame")
    _print_first_step(p["first_step"])
    print("ratios and targets:")
    for name, value in p["ratios"].items():
        if value is None:
            continue
        target = p["targets"].get(name)
        mark = "" if target is None else f"   target >= {target['target']:,}: {'met' if target['met'] else 'NOT met'}"
        print(f"  {name:<40} {value:>14,.2f}{mark}")


if __name__ == "__main__":
    main()
