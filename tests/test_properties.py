"""Property tests (hypothesis) over random valid and invalid configurations of every registered id.

Valid configurations draw each keyword from the range the env docstrings (bauv_gym.envs `_COMMON_ARGUMENTS`, the RL
view's RLConfig, the residual view's ResidualConfig) and the validation code state, kept to cheap settings (episodes of
at most 2 s, a few tens of steps). Properties: observations in the observation space and finite; `reset(seed)`
deterministic; the native vector env equal to N single envs (SyncVectorEnv); rewards within the bounds the reward
formulas give (bauv_gym.task.step_reward, bauv_gym.wrappers.learner_reward); invalid configurations refused with a
ValueError naming the bad keyword (TypeError for an unknown keyword), never another exception, a hang or a NaN.

Budget: the "default" profile (tests/conftest.py) runs a few examples per test; `--hypothesis-profile=long` many.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, assume, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import bauv_gym  # noqa: E402,F401  (registration)
from bauv_gym.envs import COST_CAP, EFFORT_WEIGHT, DIVE, YAW  # noqa: E402
from bauv_gym.wrappers import TOLERANCE_FRACTIONS  # noqa: E402

ALL_IDS = tuple(sorted(env_id for env_id in gym.registry if env_id.startswith("BAUV")))
RAW_IDS = tuple(i for i in ALL_IDS if gym.spec(i).vector_entry_point is not None)
MAX_STEPS = 16  # agent steps per example
PLANES = {"dive": DIVE, "yaw": YAW}
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


def kind_of(env_id: str) -> str:
    return "residual" if "Residual" in env_id else "rl" if env_id.endswith("RL-v0") else "raw"


def plane_of(env_id: str) -> str:
    return "dive" if "Dive" in env_id else "yaw"


def test_the_id_lists_cover_every_registered_id():
    # 13 ids: 4 raw (with vector entry points), 5 RL views, 4 residual views
    assert len(ALL_IDS) == 13 and len(RAW_IDS) == 4
    assert sorted(kind_of(i) for i in ALL_IDS).count("rl") == 5


# ----- strategies -------------------------------------------------------------------------------------------------
def _pair(draw, limit):
    a, b = draw(st.floats(-limit, limit)), draw(st.floats(-limit, limit))
    return (min(a, b), max(a, b))


def _amplitude(draw, limit, low=None):
    low = -limit if low is None else low
    if draw(st.booleans()):
        return draw(st.floats(low, limit))
    a, b = draw(st.floats(low, limit)), draw(st.floats(low, limit))
    return (min(a, b), max(a, b))


@st.composite
def raw_kwargs(draw, env_id: str, rl_view: bool = False):
    """Keyword arguments of the raw env, each from its documented valid range (some left at the default)."""
    plane = PLANES[plane_of(env_id)]
    preset = gym.spec(env_id).kwargs.get("realism", "thesis")
    maybe = lambda: draw(st.booleans())  # noqa: E731
    kw: dict = {"episode_duration": draw(st.floats(0.02, 2.0))}
    if maybe():
        kw["fin_frequency"] = draw(st.floats(0.5, 100.0))  # (0, 100] Hz
    f = kw.get("fin_frequency", 8.0)
    if maybe():
        kw["control_period"] = draw(st.floats(1.0 / (64 * f), min(0.25, 4.0 / f)))
    if maybe():
        kw["substeps"] = draw(st.integers(1, 1000))  # [1, 1000] when given
    if maybe():
        kw["fin_uncertainty"] = draw(st.floats(0.0, 1.0, exclude_max=True))  # [0, 1)
    if maybe():
        kw["randomization"] = draw(st.sampled_from(("scalar", "per-coefficient")))
    if not rl_view and maybe():
        kw["observation"] = draw(st.sampled_from(("output", "state")))
    observed_state = rl_view or kw.get("observation") == "state"
    if maybe():
        kw["fin_set"] = draw(st.sampled_from(("sec3.3", "sec6.4")))
    if maybe():
        kw["d_cg"] = draw(st.floats(-1.0, 1.0))  # a finite arm (m); the chapters use 0.04-0.18
    if maybe():
        kw["reference"] = draw(st.sampled_from(("filter", "exponential", "sinusoidal")))
    y_lim = plane.envelope[plane.output_index]
    if maybe():
        kw["target_range"] = _pair(draw, y_lim)  # -limit <= low <= high <= limit
    if maybe():
        kw["max_bias_angle"] = draw(st.floats(1e-3, math.pi / 2))  # (0, pi/2]
    if maybe():
        kw["fin_ripple_scale"] = draw(st.floats(0.0, 4.0))  # [0, 4]
    linear = draw(st.booleans()) and maybe()
    if linear:  # the exact hold takes no rate limit, lag or disturbance
        kw.update(model="linear", actuator_rate_limit=math.inf, actuator_time_constant=0.0, disturbance={})
    if maybe():
        kw["actuator_delay_steps"] = draw(st.integers(0, 40))  # int >= 0 (at most 10000)
    if not linear and maybe():
        kw["actuator_rate_limit"] = draw(st.one_of(st.floats(1e-2, 1e3), st.just(math.inf)))  # > 0, inf = none
    if not linear and maybe():
        kw["actuator_time_constant"] = draw(st.floats(0.0, 1.0))  # >= 0
    names = plane.state_names
    observed = names if observed_state else (names[plane.output_index],)
    for key in ("sensor_noise_std", "sensor_bias_std"):
        if maybe():
            if maybe():
                kw[key] = draw(st.floats(0.0, 0.5))
            else:
                kw[key] = {n: draw(st.floats(0.0, 0.5)) for n in draw(st.lists(st.sampled_from(observed), unique=True))}
    if not linear and maybe():
        disturbance: dict = {}
        if maybe():
            disturbance["force"] = _amplitude(draw, 20.0)
        if maybe():
            disturbance["moment"] = _amplitude(draw, 2.0)
        if maybe():
            disturbance["wave"] = {"force": _amplitude(draw, 10.0), "moment": _amplitude(draw, 1.0),
                                   "frequency": draw(st.one_of(st.just("fin"), st.floats(0.0, 20.0))),
                                   "phase": _amplitude(draw, math.pi)}
        if maybe():
            std = draw(st.floats(0.0, 0.1))
            disturbance["current"] = {"speed": _amplitude(draw, 0.3), "std": std,
                                      "time_constant": draw(st.floats(0.1, 100.0)) if std > 0 or maybe() else math.inf}
        kw["disturbance"] = disturbance
    if maybe():
        envelope = plane.envelope
        ranges = {}
        for i in draw(st.lists(st.integers(0, len(names) - 1), unique=True)):
            limit = min(envelope[i], 10.0) / 2  # inside the envelope
            ranges[names[i]] = draw(st.floats(0.0, limit)) if maybe() else _pair(draw, limit)
        kw["initial_state_range"] = ranges
    if preset == "realistic" and linear:
        kw["disturbance"] = {}
    return kw


def _observes_applied(env_id, kw) -> bool:
    """Whether the raw env under the view (observation='state') observes the applied angle (a non-ideal actuator)."""
    from bauv_gym.envs import ENV_KEYWORDS, BAUVDiveEnv, BAUVYawEnv

    raw = {k: v for k, v in {**gym.spec(env_id).kwargs, **kw}.items() if k in ENV_KEYWORDS}
    env_class = BAUVDiveEnv if plane_of(env_id) == "dive" else BAUVYawEnv
    return env_class(**{**raw, "observation": "state"}).observes_applied_angle


@st.composite
def valid_kwargs(draw, env_id: str):
    """gym.make keyword arguments of `env_id`: the raw env's, plus the RL (and residual) view's settings."""
    kind, plane = kind_of(env_id), PLANES[plane_of(env_id)]
    kw = draw(raw_kwargs(env_id, rl_view=kind != "raw"))
    if kind == "raw":
        return kw
    spec_kwargs = gym.spec(env_id).kwargs
    beta_max = kw.get("max_bias_angle", math.radians(70.0))
    maybe = lambda: draw(st.booleans())  # noqa: E731
    if maybe() or beta_max < 0.15:  # (0, max_bias_angle]; the defaults (0.1, 0.15 rad) need beta_max above them
        kw["bias_limit"] = draw(st.floats(1e-3, beta_max))
    if maybe():
        kw["repeat"] = draw(st.integers(1, 20))
    kind_given = draw(st.sampled_from((None, "env", "sqrt", "log")))
    if kind_given is not None:
        kw["reward_kind"] = kind_given
    reward_kind = kind_given or spec_kwargs.get("reward_kind", "sqrt")
    for key in ("reward_scale", "reward_offset", "terminal_reward"):
        if maybe():
            kw[key] = draw(st.floats(-100.0, 100.0))
    if reward_kind == "log" and maybe():
        low, high = (fraction * plane.error_scale for fraction in TOLERANCE_FRACTIONS)
        kw["reward_tolerance"] = draw(st.floats(low, high))
    elif reward_kind != "log" and "reward_tolerance" in spec_kwargs:
        kw["reward_tolerance"] = None
    if maybe():
        kw["observe_position"] = draw(st.booleans())
    if maybe():
        kw["integral_band"] = draw(st.one_of(st.none(), st.floats(1e-3, 10.0)))
    if maybe():
        applied = _observes_applied(env_id, kw)
        kw["observe_applied"] = draw(st.sampled_from((None, False, True) if applied else (None, False)))
    if kind == "residual":
        if maybe() or beta_max < 0.05:  # (0, max_bias_angle]; the default 0.05 rad needs beta_max above it
            kw["correction_limit"] = draw(st.floats(1e-3, beta_max))
        if maybe():
            kw["observe_base"] = draw(st.booleans())
        if maybe():
            kw["base_scale"] = draw(st.floats(1e-2, 10.0))
        if maybe():
            kw["base_design"] = draw(st.sampled_from(("thesis", "tuned-nominal", "tuned-realistic")))
    return kw


def _make(env_id, kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. the dive reference-rate warning of a fast reference to a far target
        return gym.make(env_id, disable_env_checker=True, **kw)


def _rollout(env, seed, actions):
    """(reset output, [step outputs]) with the episode restarted (seed + 1, + 2, ...) when it ends."""
    out = [env.reset(seed=seed)]
    restarts = 0
    for a in actions:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            restarts += 1
            out.append(env.reset(seed=seed + restarts))
    return out


def _actions(draw_seed, env, n=MAX_STEPS, scale=1.5):
    rng = np.random.default_rng(draw_seed)
    high = float(env.action_space.high[0])
    return rng.uniform(-scale * high, scale * high, size=(n,) + env.action_space.shape).astype(np.float32)


ids_ = pytest.mark.parametrize("env_id", ALL_IDS)


# ----- valid configurations -----------------------------------------------------------------------------------------
@ids_
@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), seed=st.integers(0, 2**31 - 1))
def test_observations_stay_in_the_space_and_finite(env_id, data, seed):
    kw = data.draw(valid_kwargs(env_id), label="kwargs")
    env = _make(env_id, kw)
    space = env.observation_space
    for out in _rollout(env, seed, _actions(seed, env)):
        obs = out[0]
        assert obs.dtype == space.dtype and np.all(np.isfinite(obs)), obs
        assert space.contains(obs), (obs, space)


@ids_
@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), seed=st.integers(0, 2**31 - 1))
def test_reset_with_a_seed_is_deterministic(env_id, data, seed):
    kw = data.draw(valid_kwargs(env_id), label="kwargs")
    env_1, env_2 = _make(env_id, kw), _make(env_id, kw)
    actions = _actions(seed, env_1, n=8)
    first = _rollout(env_1, seed, actions)
    assert data_equivalence(first, _rollout(env_2, seed, actions), exact=True)  # two envs
    assert data_equivalence(first, _rollout(env_1, seed, actions), exact=True)  # the same env again


def test_determinism_check_can_fail():
    """Negative control: the comparison above tells two seeds apart."""
    env = gym.make("BAUVDive-v0", episode_duration=0.5)
    actions = _actions(0, env, n=4)
    assert not data_equivalence(_rollout(env, 1, actions), _rollout(env, 2, actions), exact=True)


@pytest.mark.parametrize("env_id", RAW_IDS)
@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), seed=st.integers(0, 2**31 - 1), num_envs=st.integers(1, 3))
def test_the_vector_env_equals_n_single_envs(env_id, data, seed, num_envs):
    kw = data.draw(raw_kwargs(env_id), label="kwargs")
    kw["episode_duration"] = min(kw["episode_duration"], 0.2)  # episodes end (autoreset) within the run
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        native = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kw)
        sync = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kw)
    assert native.single_observation_space == sync.single_observation_space
    assert native.single_action_space == sync.single_action_space
    _assert_vector_equal(native.reset(seed=seed), sync.reset(seed=seed))
    rng = np.random.default_rng(seed)
    high = float(native.single_action_space.high[0])
    for _ in range(MAX_STEPS):
        actions = rng.uniform(-1.5 * high, 1.5 * high, size=(num_envs, 1)).astype(np.float32)
        _assert_vector_equal(native.step(actions), sync.step(actions))


def _assert_vector_equal(native, sync):
    """Equal arrays (1e-12) and info dicts (the same keys and `_key` masks) of a vector env's reset or step."""
    *arrays_n, info_n = native
    *arrays_s, info_s = sync
    for a, b in zip(arrays_n, arrays_s):
        np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=0, atol=1e-12)
    assert set(info_n) == set(info_s)
    for key, value in info_s.items():
        if key.startswith("_"):
            np.testing.assert_array_equal(info_n[key], value, err_msg=key)
        else:
            np.testing.assert_allclose(np.asarray(info_n[key], dtype=float), np.asarray(value, dtype=float), rtol=0,
                                       atol=1e-12, err_msg=key)


def test_vector_comparison_can_fail():
    """Negative control: another seed on one side fails the comparison."""
    native = gym.make_vec("BAUVDive-v0", num_envs=2, episode_duration=0.1)
    sync = gym.make_vec("BAUVDive-v0", num_envs=2, vectorization_mode="sync", episode_duration=0.1)
    with pytest.raises(AssertionError):
        _assert_vector_equal(native.reset(seed=0), sync.reset(seed=1))


def reward_bounds(env, terminated: bool, time: float) -> tuple[float, float]:
    """[low, high] of one step's reward from the reward formulas (the env docstrings' Rewards, learner_reward)."""
    base = env.unwrapped
    T_c, duration = base.control_period, base.episode_duration
    worst_rate = COST_CAP + EFFORT_WEIGHT  # the capped tracking cost plus the largest effort, |beta| <= beta_max
    config = getattr(env, "config", None)
    if config is None:  # raw: -T_c [min((e / e_s)^2, 100) + 0.01 (beta / beta_max)^2], -100 (t_end - t) on termination
        penalty = COST_CAP * max(duration - time, 0.0) if terminated else 0.0
        return -T_c * worst_rate - penalty, -penalty
    if terminated:
        return config.terminal_reward, config.terminal_reward
    p = env.reward_params
    g = {"env": worst_rate, "sqrt": math.sqrt(worst_rate),
         "log": math.sqrt(COST_CAP) * math.log1p(worst_rate / p.cost_floor) / math.log1p(COST_CAP / p.cost_floor)}[p.kind]
    ends = (p.offset, p.offset - p.scale * g)
    return min(ends), max(ends)


def _unwrap_view(env):
    """The RL or residual view inside gym.make's wrappers (its config and reward_params), or the raw env."""
    while not hasattr(env, "config") and hasattr(env, "env"):
        env = env.env
    return env


@ids_
@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), seed=st.integers(0, 2**31 - 1))
def test_the_reward_stays_within_its_bounds(env_id, data, seed):
    kw = data.draw(valid_kwargs(env_id), label="kwargs")
    env = _make(env_id, kw)
    view = _unwrap_view(env)
    for out in _rollout(env, seed, _actions(seed, env)):
        if len(out) == 2:
            continue
        _, reward, terminated, _, info = out
        low, high = reward_bounds(view, terminated, info["time"])
        tol = 1e-9 * max(1.0, abs(low), abs(high))
        assert math.isfinite(reward) and low - tol <= reward <= high + tol, (reward, low, high, terminated)


def test_the_reward_bounds_can_fail():
    """Negative control: a reward outside the bounds (here the capped cost of a whole extra second) is caught."""
    env = gym.make("BAUVDive-v0", episode_duration=1.0)
    low, high = reward_bounds(env, False, 0.0)
    assert low == pytest.approx(-env.unwrapped.control_period * 100.01) and high == 0.0
    assert not low <= -100.0 <= high


# ----- invalid configurations ---------------------------------------------------------------------------------------
NAN, INF = math.nan, math.inf
# (keyword, bad values): out-of-range numbers, NaN and inf, wrong types (strings, bools, lists, None where not allowed)
BAD_RAW = {
    "fin_frequency": [0.0, -8.0, 101.0, NAN, INF, "8", True, [8.0], None],
    "control_period": [0.0, -0.01, NAN, INF, "0.01", True, [0.01]],
    "substeps": [0, -1, 1.5, 1001, NAN, INF, "4", True],
    "fin_uncertainty": [-0.1, 1.0, NAN, "0.25", True, None],
    "randomization": ["gaussian", 1, None, ["scalar"]],
    "observation": ["pixels", 1, None, ["state"]],
    "fin_set": ["sec9.9", 3, ["sec3.3"]],
    "d_cg": [NAN, INF, "0.1", True],
    "reference": ["ramp", 0, None],
    "target_range": [(1.0, -1.0), (NAN, 1.0), (0.0, 1e6), "ab", 1.0, (1.0, 2.0, 3.0)],
    "episode_duration": [0.0, -1.0, NAN, INF, 1e9, "60", True, None],
    "max_bias_angle": [0.0, -0.1, 2.0, NAN, "1", True, None],
    "model": ["quadratic", 1, None],
    "realism": ["perfect", 1, None],
    "fin_ripple_scale": [-1.0, 4.5, NAN, INF, "1", True, None],
    "actuator_delay_steps": [-1, 1.5, 10001, NAN, INF, "4", True],
    "actuator_rate_limit": [0.0, -1.0, NAN, "10", True],
    "actuator_time_constant": [-1.0, NAN, INF, "0.01", True],
    "sensor_noise_std": [-1.0, NAN, INF, "0.1", True, {"bogus": 0.1}],
    "sensor_bias_std": [-1.0, NAN, "0.1", {"bogus": 0.1}],
    "disturbance": ["waves", {"forc": 1.0}, {"force": NAN}, {"force": (2.0, 1.0)}, {"force": "1"},
                    {"wave": {"frequency": -1.0}}, {"current": {"std": 0.1}}, {"current": {"time_constant": 0.0}}],
    "initial_state_range": ["rest", {"bogus": 1.0}, {"w": 1e9}, {"w": (2.0, 1.0)}, {"w": NAN}, {"w": "1"}],
}
BAD_RL = {
    "bias_limit": [0.0, -0.1, 10.0, NAN, INF, "0.1", True, None],
    "repeat": [0, -1, 1.5, NAN, INF, "8", True, None],
    "reward_kind": ["exp", 1, None],
    "reward_scale": [NAN, INF, "1", True, None],
    "reward_offset": [NAN, -INF, "1", True, None],
    "terminal_reward": [NAN, INF, "0", True, None],
    "reward_tolerance": [0.0, -1.0, 1e-300, 1e3, NAN, INF, "0.01", True],
    "observe_position": ["yes", 1, None],
    "integral_band": [0.0, -1.0, NAN, INF, "0.1", True],
    "observe_applied": ["yes", 2],
}
BAD_RESIDUAL = {
    "correction_limit": [0.0, -0.05, 10.0, NAN, INF, "0.05", True, None],
    "observe_base": ["yes", 2, None],
    "base_scale": [0.0, -0.3, NAN, INF, "0.3", True, None],
    "base_design": ["bogus", 3, None],
}


def bad_cases(env_id):
    kind = kind_of(env_id)
    cases = {k: v for k, v in BAD_RAW.items() if not (kind != "raw" and k == "observation")}
    if kind != "raw":
        cases.update(BAD_RL)
    if kind == "residual":
        cases.update(BAD_RESIDUAL)
    return [(k, v) for k, values in cases.items() for v in values]


@ids_
@settings(suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(data=st.data())
def test_an_invalid_configuration_raises_a_value_error_naming_the_keyword(env_id, data):
    key, value = data.draw(st.sampled_from(bad_cases(env_id)), label="bad")
    if key == "reward_tolerance":  # the log reward's setting: with the log reward, so the range check is what refuses it
        kw = {"reward_kind": "log", key: value}
    elif key == "observe_applied":  # True with an ideal actuator is refused too
        kw = {"realism": "thesis", key: True} if value == 2 else {key: value}
    else:
        kw = {key: value}
    kw.setdefault("episode_duration", 0.5)
    _assert_refused(env_id, kw, key)


def _assert_refused(env_id, kw, key):
    try:
        env = gym.make(env_id, disable_env_checker=True, **kw)
    except ValueError as err:
        assert key in str(err), f"{kw}: the ValueError does not name {key!r}: {err}"
        return
    except Exception as err:  # noqa: BLE001 - the property is that nothing else comes out
        pytest.fail(f"{env_id} {kw}: {type(err).__name__} instead of ValueError: {err}")
    obs, _ = env.reset(seed=0)
    pytest.fail(f"{env_id} {kw}: accepted (first observation {obs})")


@ids_
@settings(suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(data=st.data())
def test_a_misspelled_keyword_raises_a_type_error_naming_it(env_id, data):
    valid = sorted(_valid_keywords(env_id))
    word = data.draw(st.sampled_from(valid), label="keyword")
    i = data.draw(st.integers(0, len(word) - 1), label="position")
    typo = word[:i] + word[i + 1:] if len(word) > 3 else word + "x"  # one letter dropped
    assume(typo not in valid and typo)
    with pytest.raises(TypeError, match=f"unexpected keyword argument '{typo}'") as raised:
        gym.make(env_id, disable_env_checker=True, **{typo: 1.0})
    assert "valid keywords are" in str(raised.value)


def _valid_keywords(env_id):
    from bauv_gym.envs import ENV_KEYWORDS
    from bauv_gym.residual import ResidualConfig
    from bauv_gym.wrappers import RLConfig

    kind = kind_of(env_id)
    keys = set(ENV_KEYWORDS)
    if kind != "raw":
        keys |= set(RLConfig.__dataclass_fields__)
    if kind == "residual":
        keys |= set(ResidualConfig.__dataclass_fields__) - {"base_factory"}
    return keys


def test_the_refusal_check_can_fail():
    """Negative controls: a valid value is 'accepted' (the check fails), and a ValueError naming another keyword fails."""
    with pytest.raises(pytest.fail.Exception, match="accepted"):
        _assert_refused("BAUVDive-v0", {"fin_frequency": 8.0, "episode_duration": 0.5}, "fin_frequency")
    with pytest.raises(AssertionError, match="does not name"):
        _assert_refused("BAUVDive-v0", {"fin_frequency": NAN}, "d_cg")


@pytest.mark.xfail(strict=True, reason="known: the RL view's docstring (bauv_gym/wrappers.py, docs/rl.md, README) puts the "
                   "learner reward in [0, 1], but the cost rate can exceed the cap by the effort term (100 + 0.01 "
                   "(beta / beta_max)^2), so 1 - 0.1 sqrt(c) dips to about -5e-5 and a termination (0) beats that step")
def test_the_default_learner_reward_stays_in_the_documented_unit_interval():
    env = gym.make("BAUVDiveRL-v0")
    env.reset(seed=0, options={"initial_state": [0.0, 0.0, 20.0, 0.0], "target": 3.0})  # |e| > 10 e_s: the capped cost
    _, reward, terminated, _, _ = env.step(np.array([1.0], dtype=np.float32))  # full bias: the effort term on top
    assert not terminated and 0.0 <= reward <= 1.0, reward
