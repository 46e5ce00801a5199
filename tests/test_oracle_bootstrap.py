"""bauv_gym.evaluation.bootstrap_ci(method="percentile") on a sample where BCa is undefined (mutation run 8b): the
percentile interval asks scipy for the percentile method itself, so it neither warns about BCa nor differs from the
resampled medians' percentiles computed here."""

import warnings

import numpy as np

from bauv_gym.evaluation import bootstrap_ci

DEGENERATE = np.array([0.0, 0.0, 0.0, 0.0, 1.0])  # the median of most resamples is 0: BCa's bias correction is infinite


def test_a_percentile_interval_where_bca_is_undefined_is_quiet_and_by_hand():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = bootstrap_ci(DEGENERATE, np.median, n_resamples=400, seed=5, method="percentile")
    assert [str(w.message) for w in caught] == []
    medians = np.median(DEGENERATE[np.random.default_rng(5).integers(0, 5, (400, 5))], axis=1)
    assert tuple(got) == (float(np.percentile(medians, 2.5)), float(np.percentile(medians, 97.5)))
