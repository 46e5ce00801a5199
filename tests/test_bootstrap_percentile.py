"""bauv_gym.evaluation.bootstrap_ci(method="percentile"): agents.validate's interval of a classical row's
mean return (docs/rl.md's validation tables), bit for bit the 2.5 / 97.5 percentiles of the means of
2000 resamples drawn by default_rng(seed), as agents.validate computed them before it used bootstrap_ci."""

import numpy as np
import pytest

from bauv_gym.evaluation import bootstrap_ci

# a skewed sample, as the dive returns are (one lost episode dominates): BCa and percentile differ on it
SKEWED = np.array([-12.1, -13.4, -11.8, -12.9, -460.0, -12.2, -14.0, -12.6, -13.1, -11.9, -12.4, -13.8])


def _percentile_by_hand(x, n_resamples=2000, seed=0, levels=(2.5, 97.5)):
    means = x[np.random.default_rng(seed).integers(0, x.size, (n_resamples, x.size))].mean(axis=1)
    return tuple(float(np.percentile(means, q)) for q in levels)


@pytest.mark.parametrize("seed, n_resamples", [(0, 2000), (3, 500)])
def test_percentile_interval_is_the_resampled_means_percentiles(seed, n_resamples):
    got = bootstrap_ci(SKEWED, np.mean, n_resamples=n_resamples, seed=seed, method="percentile")
    assert tuple(got) == _percentile_by_hand(SKEWED, n_resamples, seed)  # exactly, not approximately
    assert tuple(bootstrap_ci(SKEWED, np.mean, confidence=0.5, n_resamples=n_resamples, seed=seed,
                              method="percentile")) == _percentile_by_hand(SKEWED, n_resamples, seed, (25.0, 75.0))


def test_the_method_matters_and_bca_stays_the_default():
    percentile = bootstrap_ci(SKEWED, method="percentile")
    bca = bootstrap_ci(SKEWED, method="BCa")
    assert bootstrap_ci(SKEWED) == bca and percentile != bca
    assert percentile.low < SKEWED.mean() < percentile.high


def test_validate_reports_the_mean_and_its_percentile_interval():
    from agents.validate import bootstrap_mean

    assert bootstrap_mean(SKEWED) == (float(SKEWED.mean()), *_percentile_by_hand(SKEWED))
    assert bootstrap_mean(SKEWED, reps=500, seed=3) == (float(SKEWED.mean()), *_percentile_by_hand(SKEWED, 500, 3))


def test_an_unknown_method_is_refused():
    with pytest.raises(ValueError, match=r"method='bca' is not valid; choose 'BCa' or 'percentile'"):
        bootstrap_ci(SKEWED, method="bca")
