import math

import numpy as np
import pytest
from scipy import stats

from rtmr.eval.stats import mean_ci


@pytest.mark.parametrize("values", [[0.9, 0.92, 0.95], [1.0, 2.0, 4.0, 8.0, 16.0], list(np.linspace(0, 1, 20))])
def test_ci_matches_scipy(values):
    est = mean_ci(values)
    lo, hi = stats.t.interval(0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values))
    assert est.mean == pytest.approx(np.mean(values))
    assert est.half_width == pytest.approx((hi - lo) / 2)
    assert est.n == len(values)


def test_ci_of_one_value_is_undefined_and_of_none_is_an_error():
    assert math.isnan(mean_ci([0.5]).half_width)
    with pytest.raises(ValueError):
        mean_ci([])
