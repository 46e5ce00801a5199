"""Red-team table: hostile inputs and misuse of the envs, each case with its expected outcome and what happened.

    python -m benchmarks.red_team                # prints the markdown table; exit status 1 if a row differs
    python -m benchmarks.red_team --write-docs   # also writes docs/results/red_team.md (one provenance line)

Each case runs in this process in well under a second (after the step kernels compile or load) and returns a short
outcome ("ValueError naming fin_frequency", "continues identically", ...); a row passes when it reads as expected.
tests/test_red_team.py runs the command and checks every row.
"""

from __future__ import annotations

import argparse
import copy
import datetime
import json
import math
import os
import pickle
import signal
import subprocess
import warnings
from typing import Callable

import gymnasium as gym
import numpy as np

import bauv_gym  # noqa: F401  (registration)
from agents import atomic, cli

DOCS_PATH = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "results", "red_team.md")
COMMAND = "python -m benchmarks.red_team --write-docs"


def refusal(fn: Callable[[], object], name: str) -> str:
    """What calling `fn` did: "<Error> naming <name>", "<Error> not naming <name>: ...", or "accepted"."""
    try:
        fn()
    except Exception as err:  # noqa: BLE001 - the outcome is the row
        named = "naming" if name in str(err) else "not naming"
        return f"{type(err).__name__} {named} {name}"
    return "accepted"


def same(a, b) -> bool:
    from gymnasium.utils.env_checker import data_equivalence

    return data_equivalence(a, b, exact=True)


def _steps(env, actions):
    return [env.step(a) for a in actions]


# ----- the cases ----------------------------------------------------------------------------------------------------
def nan_keyword():
    return refusal(lambda: gym.make("BAUVDive-v0", fin_frequency=math.nan), "fin_frequency")


def quoted_number():
    return refusal(lambda: gym.make("BAUVDive-v0", fin_ripple_scale="1"), "fin_ripple_scale")


def bool_for_number():
    return refusal(lambda: gym.make("BAUVDiveRL-v0", repeat=True), "repeat")


def infinite_repeat():
    return refusal(lambda: gym.make("BAUVYawRL-v0", repeat=math.inf), "repeat")


def misspelled_keyword():
    try:
        gym.make("BAUVDive-v0", fin_frequncy=8.0)
    except TypeError as err:
        return "TypeError suggesting fin_frequency" if "did you mean 'fin_frequency'" in str(err) else f"TypeError: {err}"
    return "accepted"


def misspelled_rl_keyword():
    try:
        gym.make("BAUVDiveResidualRL-v0", correction_limt=0.1)
    except TypeError as err:
        return "TypeError suggesting correction_limit" if "did you mean 'correction_limit'" in str(err) else f"TypeError: {err}"
    return "accepted"


def out_of_range_target_option():
    env = gym.make("BAUVDive-v0")
    return refusal(lambda: env.reset(seed=0, options={"target": 150.0}), "target")


def nan_action():
    env = gym.make("BAUVYaw-v0")
    env.reset(seed=0)
    return refusal(lambda: env.step(np.array([np.nan], np.float32)), "not finite")


def mis_shaped_raw_action():
    env = gym.make("BAUVDive-v0")
    env.reset(seed=0)
    return refusal(lambda: env.step(np.zeros(2, np.float32)), "shape")


def mis_shaped_rl_action():
    env = gym.make("BAUVDiveRL-v0")
    env.reset(seed=0)
    return refusal(lambda: env.step(np.zeros((1, 2), np.float32)), "shape")


def mis_shaped_vector_actions():
    venv = gym.make_vec("BAUVDive-v0", num_envs=4)
    venv.reset(seed=0)
    return refusal(lambda: venv.step(np.zeros((3, 1), np.float32)), "shape")


def step_before_reset():
    return refusal(lambda: gym.make("BAUVDive-v0").unwrapped.step(np.zeros(1, np.float32)), "reset")


def negative_seed():
    venv = gym.make_vec("BAUVDive-v0", num_envs=2)
    return refusal(lambda: venv.reset(seed=-1), "seed")


def huge_num_envs():
    return refusal(lambda: gym.make_vec("BAUVDive-v0", num_envs=2**40), "num_envs")


def huge_substeps():
    return refusal(lambda: gym.make("BAUVDive-v0", substeps=10**6), "substeps")


def huge_episode():
    return refusal(lambda: gym.make("BAUVDive-v0", episode_duration=1e12), "episode_duration")


def tiny_reward_tolerance():
    return refusal(lambda: gym.make("BAUVDiveRL-v0", reward_kind="log", reward_tolerance=1e-300), "reward_tolerance")


def nan_disturbance():
    return refusal(lambda: gym.make("BAUVYaw-v0", disturbance={"force": np.float32("nan")}), "disturbance['force']")


def controller_on_rl_view():
    from baselines import make_controller

    return refusal(lambda: make_controller("servo", gym.make("BAUVDiveRL-v0"), k=0), "BAUVDive-v0")


def nan_observation_into_controller():
    from baselines import make_controller

    env = gym.make("BAUVDive-v0", observation="state")
    controller = make_controller("servo", env, k=0)
    obs, _ = env.reset(seed=0)
    obs[2] = np.nan
    return refusal(lambda: controller.act(obs), "not finite")


def pickle_mid_episode():
    env = gym.make("BAUVDiveRealistic-v0", episode_duration=1.0)
    env.reset(seed=1)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(20, 1)).astype(np.float32)
    _steps(env, actions[:10])
    clone = pickle.loads(pickle.dumps(env))
    return "continues identically" if same(_steps(env, actions[10:]), _steps(clone, actions[10:])) else "diverges"


def deepcopy_vector_mid_episode():
    venv = gym.make_vec("BAUVYawRealistic-v0", num_envs=4, episode_duration=0.2)
    venv.reset(seed=2)
    actions = np.random.default_rng(1).uniform(-1, 1, size=(40, 4, 1)).astype(np.float32)
    _steps(venv, actions[:15])
    clone = copy.deepcopy(venv)
    return "continues identically" if same(_steps(venv, actions[15:]), _steps(clone, actions[15:])) else "diverges"


def pickle_sb3_vec_env_mid_episode():
    from bauv_gym.sb3 import BAUVVecEnv

    venv = BAUVVecEnv("BAUVDiveResidualRL-v0", num_envs=3, seed=3, episode_duration=0.5)
    venv.reset()
    actions = np.random.default_rng(2).uniform(-1, 1, size=(12, 3, 1)).astype(np.float32)
    for a in actions[:4]:
        venv.step(a)
    clone = pickle.loads(pickle.dumps(venv))
    ok = all(np.array_equal(x, y) for a in actions[4:] for x, y in zip(venv.step(a)[:3], clone.step(a)[:3]))
    return "continues identically" if ok else "diverges"


def interrupted_rollout():
    """A KeyboardInterrupt (a timer signal) lands somewhere inside a rollout; a seeded reset then gives what a fresh env gives."""
    venv = gym.make_vec("BAUVDive-v0", num_envs=8, episode_duration=0.5)
    venv.reset(seed=0)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    interrupted = False
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.02)
        for _ in range(10**6):
            venv.step(np.full((8, 1), 0.3, np.float32))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    if not interrupted:
        return "not interrupted"
    fresh = gym.make_vec("BAUVDive-v0", num_envs=8, episode_duration=0.5)
    actions = np.full((5, 8, 1), -0.2, np.float32)
    a = [venv.reset(seed=5)] + _steps(venv, actions)
    b = [fresh.reset(seed=5)] + _steps(fresh, actions)
    return "recovers on a seeded reset" if same(a, b) else "corrupted"


def leaving_the_envelope():
    env = gym.make("BAUVYaw-v0", model="linear", control_period=500.0, episode_duration=1e4)
    env.reset(seed=0)
    with np.errstate(all="raise"):
        obs, reward, terminated, _, _ = env.step(np.array([0.5], np.float32))
    ok = terminated and np.all(np.isfinite(obs)) and math.isfinite(reward) and obs in env.observation_space
    return "terminates, finite obs and reward" if ok else f"terminated={terminated}, obs={obs}, reward={reward}"


def strict_json():
    from benchmarks.compare import strict_json_text

    def refuse(token):
        raise ValueError(token)

    out = json.loads(strict_json_text({"rms": float("nan"), "max": math.inf}), parse_constant=refuse)
    return "null, noted" if out["rms"] is None and out["max"] is None and "non_finite" in out["notes"] else f"{out}"


def sb3_set_attr():
    from bauv_gym.sb3 import BAUVVecEnv

    return refusal(lambda: BAUVVecEnv("BAUVDiveRL-v0", num_envs=2).set_attr("repeat", 4), "share one configuration")


# (case, expected, function)
CASES: list[tuple[str, str, Callable[[], str]]] = [
    ("fin_frequency=nan", "ValueError naming fin_frequency", nan_keyword),
    ('fin_ripple_scale="1" (a quoted number)', "ValueError naming fin_ripple_scale", quoted_number),
    ("RL view repeat=True (a bool)", "ValueError naming repeat", bool_for_number),
    ("RL view repeat=inf", "ValueError naming repeat", infinite_repeat),
    ("misspelled fin_frequncy", "TypeError suggesting fin_frequency", misspelled_keyword),
    ("misspelled correction_limt (residual view)", "TypeError suggesting correction_limit", misspelled_rl_keyword),
    ("reset target=150 m (outside the envelope)", "ValueError naming target", out_of_range_target_option),
    ("NaN action", "ValueError naming not finite", nan_action),
    ("raw env action of shape (2,)", "ValueError naming shape", mis_shaped_raw_action),
    ("RL view action of shape (1, 2)", "ValueError naming shape", mis_shaped_rl_action),
    ("vector env actions of shape (3, 1) for 4 envs", "ValueError naming shape", mis_shaped_vector_actions),
    ("step before reset", "RuntimeError naming reset", step_before_reset),
    ("vector reset seed=-1", "ValueError naming seed", negative_seed),
    ("num_envs=2**40", "ValueError naming num_envs", huge_num_envs),
    ("substeps=10**6", "ValueError naming substeps", huge_substeps),
    ("episode_duration=1e12 (too many steps)", "ValueError naming episode_duration", huge_episode),
    ("reward_tolerance=1e-300 (log reward)", "ValueError naming reward_tolerance", tiny_reward_tolerance),
    ("disturbance force float32 NaN", "ValueError naming disturbance['force']", nan_disturbance),
    ("servo controller on BAUVDiveRL-v0", "ValueError naming BAUVDive-v0", controller_on_rl_view),
    ("NaN observation into the servo", "ValueError naming not finite", nan_observation_into_controller),
    ("pickle a realistic env mid-episode", "continues identically", pickle_mid_episode),
    ("deepcopy a vector env mid-episode (autoresets)", "continues identically", deepcopy_vector_mid_episode),
    ("pickle the SB3 VecEnv (residual) mid-episode", "continues identically", pickle_sb3_vec_env_mid_episode),
    ("KeyboardInterrupt inside a vector rollout", "recovers on a seeded reset", interrupted_rollout),
    ("one 500 s linear step (leaves the envelope)", "terminates, finite obs and reward", leaving_the_envelope),
    ("compare.json with NaN and inf (strict JSON)", "null, noted", strict_json),
    ("SB3 VecEnv set_attr", "AttributeError naming share one configuration", sb3_set_attr),
]


def run_cases() -> list[tuple[str, str, str]]:
    rows = []
    for case, expected, fn in CASES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                result = fn()
            except Exception as err:  # noqa: BLE001 - an unexpected exception is the row's result
                result = f"unexpected {type(err).__name__}: {err}"
        rows.append((case, expected, result))
    return rows


def table(rows) -> str:
    lines = ["| case | expected | result |", "|---|---|---|"]
    for case, expected, result in rows:
        mark = "" if result == expected else " **(differs)**"
        lines.append(f"| {case} | {expected} | {result.replace('|', '/')}{mark} |")
    return "\n".join(lines)


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=os.path.dirname(DOCS_PATH)).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_docs(text: str, path: str = DOCS_PATH) -> None:
    stamp = f"Generated by `{COMMAND}` on {datetime.date.today().isoformat()} at commit {_commit()}; not edited by hand."
    body = (f"# Red-team table (generated)\n\n{stamp}\n\nHostile inputs and misuse, each with the outcome the docs promise "
            f"and what the command saw; `tests/test_red_team.py` runs it and checks every row. How the suite is run: "
            f"[testing.md](../testing.md).\n\n{text}\n")
    atomic.write_text(path, body)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-docs", action="store_true", help=f"also write {os.path.relpath(DOCS_PATH)}")
    args = parser.parse_args(argv)
    rows = run_cases()
    text = table(rows)
    print(text)
    if args.write_docs:
        write_docs(text)
    return 0 if all(result == expected for _, expected, result in rows) else 1


if __name__ == "__main__":
    cli.run_main(main, "benchmarks.red_team")
