import gymnasium as gym
import numpy as np
import pytest

from bauv_gym.params import FIN_SETS

from conftest import ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_fin_scale_draws_reproducible_and_in_range(env_id):
    draws = []
    for seed in range(40):
        env = gym.make(env_id, fin_uncertainty=0.25)
        _, info = env.reset(seed=seed)
        draws.append(info["fin_scale"])
    again = [gym.make(env_id).reset(seed=s)[1]["fin_scale"] for s in range(40)]
    assert draws == again
    draws = np.array(draws)
    assert np.all((draws >= 0.75) & (draws <= 1.25))
    assert draws.std() > 0.05  # actually random, spread over the interval


def test_fin_scale_multiplies_all_four_vectors():
    env = gym.make("BAUVDive-v0").unwrapped
    env.reset(seed=0, options={"fin_scale": 0.75})
    nominal = FIN_SETS["sec3.3"].as_matrix()
    np.testing.assert_allclose(env.true_plant.fins.as_matrix(), 0.75 * nominal)
    np.testing.assert_allclose(env.nominal_plant.fins.as_matrix(), nominal)  # nominal untouched


def test_per_coefficient_mode():
    env = gym.make("BAUVYaw-v0", randomization="per-coefficient", fin_uncertainty=0.1).unwrapped
    _, info = env.reset(seed=5)
    scale = info["fin_scale"]
    assert scale.shape == (9, 4) and np.all((scale >= 0.9) & (scale <= 1.1)) and scale.std() > 0
    np.testing.assert_allclose(env.true_plant.fins.as_matrix(), scale * FIN_SETS["sec3.3"].as_matrix())


def test_zero_uncertainty_gives_nominal():
    env = gym.make("BAUVDive-v0", fin_uncertainty=0.0)
    _, info = env.reset(seed=1)
    assert info["fin_scale"] == 1.0


def test_episode_draws_change_across_resets():
    """Each unseeded reset after the first seeded one draws a new target and a new fin scale,
    and the sequence is reproduced by the same seed."""
    def draws(seed):
        env = gym.make("BAUVDive-v0")
        env.reset(seed=seed)
        out = []
        for _ in range(5):
            _, info = env.reset()
            out.append((info["target"], info["fin_scale"]))
        return out

    first = draws(0)
    targets, scales = zip(*first)
    assert len(set(targets)) == 5 and len(set(scales)) == 5
    assert all(-3.0 <= t <= 3.0 for t in targets) and all(0.75 <= s <= 1.25 for s in scales)
    assert draws(0) == first and draws(1) != first
