"""baselines/mpc.py outside `_step` by hand (mutation run 8): the design arguments' checks and messages, what the design
hands its QP (the cost matrices, weights and limits written out here from the env's reward and actuator), the design
cache, `actuator_limits` on stand-in env objects, the oracle's per-episode design and the per-episode copies.

The expectations are computed here: q = 1 / e_s^2 and r = w_e / beta_max^2 from the env's reward, the rate weight
w (dbeta / (R T))^2 of the docs, the lag's phi = exp(-T / tau), and the matrices padded by hand.
"""

from __future__ import annotations

import copy
import math
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("osqp")

import bauv_gym  # noqa: E402, F401  (registration)
from baselines import make_controller  # noqa: E402
from baselines.mpc import actuator_limits  # noqa: E402
from bauv_gym.envs import EFFORT_WEIGHT  # noqa: E402

DIVE_OUTPUT = np.array([0.0, 0.0, 1.0, 0.0])  # dive state (w, q, z, theta): the output is z


def dive(**kwargs):
    return gym.make("BAUVDive-v0", observation="state", **kwargs)


def weights(env):
    """(q, r) of the env's stage cost q (y - r)^2 + r beta^2: (e / e_s)^2 and w_e (beta / beta_max)^2."""
    base = env.unwrapped
    return 1.0 / base.spec_plane.error_scale**2, EFFORT_WEIGHT / base.max_bias_angle**2


def refusal(env, **design):
    with pytest.raises(ValueError) as err:
        make_controller("mpc", env, **design)
    return str(err.value)


def test_each_design_argument_is_refused_with_its_name_and_range():
    env = dive()
    message = refusal(env, horizon=3)
    assert message.startswith("unknown design argument(s) ['horizon'] for controller 'mpc'; valid: horizon_periods (")
    assert "state_weight (" in message
    expected = {
        ("horizon_periods", 0): "horizon_periods=0 is not valid; it must be an integer in [1, 64]",
        ("horizon_periods", 65): "horizon_periods=65 is not valid; it must be an integer in [0, 64]",
        ("effort_scale", 0): "effort_scale=0 is not valid; it must be a finite number in (0, inf)",
        ("disturbance", "random"): "disturbance='random' is not valid; choose 'periodic' or 'constant'",
        ("observer_gain", 1.5): "observer_gain=1.5 is not valid; it must be a finite number in (0, 1.000000000001)",
        ("envelope_fraction", 1.5): "envelope_fraction=1.5 is not valid; it must be a finite number in (0, 1.000000000001)",
        ("envelope_every", 10**6 + 1): "envelope_every=1000001 is not valid; it must be an integer in [0, 1000000]",
        ("eps", 0): "eps=0 is not valid; it must be a finite number in (0, inf)",
        ("reference_model", "step"): "reference_model='step' is not valid; choose 'ramp' or 'hold'",
        ("moves", "fast"): "moves='fast' is not valid; choose 'prestabilised', 'plain' or 'auto'",
        ("rate_weight", "high"): "rate_weight='high' is not valid; give 'auto' or a finite number > 0",
        ("rate_weight", 0): "rate_weight=0 is not valid; it must be a finite number in (0, inf)",
        ("state_weight", -1): "state_weight=-1 is not valid; it must be a finite number >= 0",
        ("state_weight", math.inf): "state_weight=inf is not valid; it must be a finite number >= 0",
    }
    for (name, value), text in expected.items():
        assert refusal(env, **{name: value}) == text, (name, value)


def test_the_design_takes_each_argument_at_its_bounds_and_hands_the_qp_the_env_cost():
    """One period, gain and fraction 1, rows every step (envelope_every=0 -> 1), a doubled effort term, a state weight:
    Q = q C C' + diag(w / envelope_i^2) on the states other than the output, r = 2 w_e / beta_max^2."""
    env = dive()
    base = env.unwrapped
    mpc = make_controller("mpc", env, horizon_periods=1, effort_scale=2.0, disturbance="constant", observer_gain=1.0,
                          envelope_fraction=1.0, envelope_every=0, eps=1e-4, reference_model="hold", state_weight=0.5)
    q, r = weights(env)
    assert (mpc.horizon_periods, mpc.horizon, mpc.steps, mpc.n) == (1, 16, 16, 4) and isinstance(mpc.horizon, int)
    assert (mpc.disturbance, mpc.reference_model, mpc.observer_gain, mpc.eps) == ("constant", "hold", 1.0, 1e-4)
    assert mpc.q == pytest.approx(q, rel=1e-12) and mpc.r == pytest.approx(2.0 * r, rel=1e-12)
    envelope = np.asarray(base.spec_plane.envelope[:4], dtype=float)
    np.testing.assert_array_equal(mpc.envelope, envelope)
    qp = mpc.qp
    assert (qp.horizon, qp.rows, qp.eps, qp.r) == (16, list(range(1, 17)), 1e-4, mpc.r)
    assert qp.input_limit == base.max_bias_angle and qp.angle_limit is None and qp.prestabilised
    Q = q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT) + np.diag(0.5 * (1.0 - DIVE_OUTPUT) / envelope**2)
    np.testing.assert_allclose(qp.Q, Q, rtol=1e-12, atol=0.0)
    # the same plant, a 0.5 envelope: the state weight's scale follows it
    half = make_controller("mpc", env, horizon_periods=1, envelope_fraction=0.5, state_weight=0.5, moves="plain")
    np.testing.assert_array_equal(half.envelope, 0.5 * envelope)
    np.testing.assert_allclose(half.qp.Q, q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT) + np.diag(2.0 * (1.0 - DIVE_OUTPUT) / envelope**2),
                               rtol=1e-12)
    assert half.moves == "plain" and not half.qp.prestabilised and (half.observer_gain, half.disturbance) == (0.3, "periodic")
    assert half.horizon_periods == 1 and half.qp.rows == [4, 8, 12, 16]


def riccati_residual(model, P, Q, r):
    """max |P[p] - (Q + A' P+ A - A' P+ b b' P+ A / (r + b' P+ b))|, P+ = P[p + 1 mod steps]."""
    worst = 0.0
    steps = model.B.shape[0]
    for p in range(steps):
        A, b, nxt = model.A[p], model.B[p], P[(p + 1) % steps]
        g = A.T @ nxt @ b
        worst = max(worst, np.abs(P[p] - (Q + A.T @ nxt @ A - np.outer(g, g) / (r + b @ nxt @ b))).max())
    return worst


@pytest.mark.parametrize("moves", ["auto", "prestabilised"])
def test_a_rate_limit_makes_the_angle_a_state_with_the_effort_on_it_and_the_rate_weight_on_the_input(moves):
    """Rate limit R: the design model (x, beta) with input dbeta; Q padded with r on the angle; the input weight
    w w_e / (R T)^2 (w = 3 given); bounds |dbeta| <= R T and |beta| <= beta_max; moves 'auto' -> plain."""
    rate = 2.0
    env = dive(actuator_rate_limit=rate)
    mpc = make_controller("mpc", env, horizon_periods=1, rate_weight=3.0, moves=moves)
    q, r = weights(env)
    T = env.unwrapped.control_period
    assert mpc.rate_limit == rate and mpc.rate_augmented and mpc.lag is None
    assert mpc.moves == ("plain" if moves == "auto" else "prestabilised") and mpc.qp.prestabilised == (moves != "auto")
    model, design, qp = mpc.model, mpc.design_model, mpc.qp
    assert design.A.shape == (16, 5, 5) and design.B.shape == (16, 5)
    Q = np.zeros((5, 5))
    Q[:4, :4] = q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT)
    Q[4, 4] = r
    r_input = 3.0 * EFFORT_WEIGHT / (rate * T) ** 2
    np.testing.assert_allclose(qp.Q, Q, rtol=1e-12, atol=0.0)
    assert qp.r == pytest.approx(r_input, rel=1e-12)
    assert qp.input_limit == pytest.approx(rate * T, rel=1e-12) and qp.angle_limit == env.unwrapped.max_bias_angle
    np.testing.assert_array_equal(design.A[:, :4, 4], model.B)  # the angle held over the step drives the plant
    assert riccati_residual(design, mpc.riccati, Q, r_input) < 1e-8 * np.abs(mpc.riccati).max()


def test_a_lag_is_a_state_with_the_effort_on_it_and_the_rate_weight_at_the_rate_it_can_follow():
    """Lag tau, no rate limit: states (x, lag output a, last command); Q has r on a and nothing on the command; the
    input (the command's change) weighs w w_e / (beta_max / tau T)^2 with w = 2 (no sensor noise), and is unbounded;
    moves 'auto' -> prestabilised (no rate limit)."""
    tau = 0.1
    env = dive(actuator_time_constant=tau)
    mpc = make_controller("mpc", env, horizon_periods=1)
    q, r = weights(env)
    T, beta_max = env.unwrapped.control_period, env.unwrapped.max_bias_angle
    phi = math.exp(-T / tau)
    assert mpc.lag == pytest.approx((phi, tau / T * (1.0 - phi)), rel=1e-12) and mpc.rate_augmented
    Q = np.zeros((6, 6))
    Q[:4, :4] = q * np.outer(DIVE_OUTPUT, DIVE_OUTPUT)
    Q[4, 4] = r
    r_input = 2.0 * EFFORT_WEIGHT / (beta_max / tau * T) ** 2
    qp = mpc.qp
    np.testing.assert_allclose(qp.Q, Q, rtol=1e-12, atol=0.0)
    assert qp.r == pytest.approx(r_input, rel=1e-12)
    assert qp.input_limit == math.inf and qp.angle_limit == beta_max
    assert mpc.moves == "prestabilised" and qp.prestabilised  # 'auto' is plain only with a rate limit
    assert riccati_residual(mpc.design_model, mpc.riccati, Q, r_input) < 1e-8 * np.abs(mpc.riccati).max()


def test_designs_are_cached_per_plant_and_load_oldest_out(monkeypatch):
    import baselines.mpc as mpc_module

    env = dive()
    mpc = make_controller("mpc", env, horizon_periods=1)
    monkeypatch.setattr(mpc_module, "DESIGN_CACHE", 2)
    plant, nominal = mpc.nominal_plant, mpc.nominal_design
    load_a, load_b = np.full((16, 4), 1e-5), np.full((16, 4), -2e-5)
    a = mpc._design_for(plant, load_a)
    np.testing.assert_allclose(a.model.D, nominal.model.D + load_a, rtol=1e-12, atol=1e-18)
    assert mpc._design_for(plant, load_a.copy()) is a  # the same bytes: the cached design
    assert mpc._design_for(plant) is nominal  # ... and the nominal one becomes the newest
    b = mpc._design_for(plant, load_b)
    np.testing.assert_allclose(b.model.D, nominal.model.D + load_b, rtol=1e-12, atol=1e-18)
    assert list(mpc._designs.values()) == [nominal, b]  # a, the oldest used, left
    assert mpc._design_for(plant) is nominal and mpc._design_for(plant, load_a) is not a


def test_actuator_limits_reads_the_env_then_its_realism_settings():
    settings = SimpleNamespace(rate_limit=3, delay_steps=2.0, time_constant=0.05)
    read = actuator_limits(SimpleNamespace(realism=SimpleNamespace(actuator=settings)))
    assert read == (3.0, 2, 0.05) and [type(v) for v in read] == [float, int, float]
    public = SimpleNamespace(actuator_rate_limit=5.0, actuator_delay_steps=1, actuator_time_constant=0.02,
                             realism=SimpleNamespace(actuator=settings))
    assert actuator_limits(public) == (5.0, 1, 0.02)
    unset = SimpleNamespace(actuator_rate_limit=None, actuator_delay_steps=None, actuator_time_constant=None)
    for base in (SimpleNamespace(), SimpleNamespace(realism=None), SimpleNamespace(realism=SimpleNamespace()),
                 SimpleNamespace(realism=SimpleNamespace(actuator=SimpleNamespace())), unset):
        read = actuator_limits(base)
        assert read == (math.inf, 0, 0.0) and [type(v) for v in read] == [float, int, float], base


def test_seen_is_the_held_command_or_the_lags_mean_and_end():
    seen = make_controller("mpc", dive(), horizon_periods=1)._seen
    assert seen(None, 0.3, 0.1) == (0.1, 0.1)
    mean, end = seen((0.25, 0.6), 0.3, 0.1)  # (phi, gamma): mean gamma a + (1 - gamma) c, end phi a + (1 - phi) c
    assert mean == pytest.approx(0.6 * 0.3 + 0.4 * 0.1, rel=1e-15) and end == pytest.approx(0.25 * 0.3 + 0.75 * 0.1, rel=1e-15)


def test_the_oracle_designs_its_episode_on_the_true_plant_and_load_and_copies_start_fresh():
    from baselines._periodic_lq import known_load_forcing, periodic_model

    env = dive(realism="realistic", episode_duration=1.0)
    oracle = make_controller("mpc-oracle", env, horizon_periods=1)
    mpc = make_controller("mpc", env, horizon_periods=1)
    assert oracle.horizon_periods == 1  # the oracle passes its design arguments on
    obs, _ = env.reset(seed=7)
    oracle.reset()
    mpc.reset()
    base, T = env.unwrapped, oracle.control_period
    truth = periodic_model(base.true_plant, T)
    load = known_load_forcing(base.true_plant, T, base.true_disturbance)
    assert np.abs(load).max() > 1e-5 and np.abs(truth.B - mpc.model.B).max() > 1e-3 * np.abs(mpc.model.B).max()
    np.testing.assert_allclose(oracle.model.B, truth.B, rtol=1e-12)
    np.testing.assert_allclose(oracle.model.D, truth.D + load, rtol=1e-12, atol=1e-18)
    design = oracle._episodes.designs[0]
    assert oracle.qp is design.qp and oracle.model is design.model and oracle.design_model is design.design_model
    assert (oracle.steps, oracle.n, oracle.horizon) == (16, 4, 16)
    delay = base.actuator_delay_steps
    assert delay > 0 and oracle.delay_steps == delay and oracle._episodes.commands.shape == (1, delay + 1)
    assert mpc._episodes.designs == [mpc.nominal_design]  # the baseline keeps its nominal design
    oracle.act(obs)
    twin = copy.copy(oracle)
    assert type(twin) is type(oracle) and twin._episodes is not oracle._episodes and twin.horizon_periods == 1
    assert twin._episodes.designs == [design] and twin._episodes.previous is None
    assert twin._episodes.commands.shape == (1, delay + 1) and not twin._episodes.commands.any()
    oracle.act(obs)
    assert oracle.solve_time_stats()["steps"] == 2


def test_the_generic_batch_resets_each_oracle_copy_on_its_vehicles_true_plant_and_load():
    """`_reset_member` (reached through baselines.base.BatchPolicy, not MPCBatch): copy i of the oracle is designed on
    vehicle i's true plant with its drawn load, and its episode state has the env's delay line."""
    from baselines._periodic_lq import known_load_forcing, periodic_model
    from baselines.base import BatchPolicy

    kwargs = dict(observation="state", episode_duration=1.0, realism="realistic")
    oracle = make_controller("mpc-oracle", gym.make("BAUVDive-v0", **kwargs), horizon_periods=1)
    vector_env = gym.make_vec("BAUVDive-v0", num_envs=2, **kwargs)
    vector_env.reset(seed=[21, 22])
    batch = BatchPolicy(oracle, 2)
    batch.reset(vector_env)
    base, T = vector_env.unwrapped, oracle.control_period
    for i, member in enumerate(batch._members):
        plant = base.true_plants[i]
        truth, load = periodic_model(plant, T), known_load_forcing(plant, T, base.true_disturbances[i])
        assert np.abs(load).max() > 1e-5
        np.testing.assert_allclose(member.model.B, truth.B, rtol=1e-12)
        np.testing.assert_allclose(member.model.D, truth.D + load, rtol=1e-12, atol=1e-18)
        assert member._episodes.designs[0].model is member.model and member.qp is member._episodes.designs[0].qp
        assert member._episodes.commands.shape == (1, oracle.delay_steps + 1) and oracle.delay_steps > 0
    assert batch._members[0].model.B.tobytes() != batch._members[1].model.B.tobytes()


def test_an_oracle_with_no_drawn_disturbance_at_the_nominal_fins_reuses_the_nominal_design():
    """No disturbance drawn (thesis env) and fin scale 1: the episode's design is the nominal one from the cache, not a
    second design with a zero load."""
    env = dive(episode_duration=1.0)
    oracle = make_controller("mpc-oracle", env, horizon_periods=1)
    env.reset(seed=0, options={"fin_scale": 1.0})
    assert env.unwrapped.true_disturbance is None
    oracle.reset()
    assert oracle._episodes.designs[0] is oracle.nominal_design and len(oracle._designs) == 1
