"""The libm-free x^(2/3) of core.powers against numpy's cube root."""

import numpy as np
import pytest

from sphdmg.core.powers import two_thirds_power


@pytest.mark.skipif(np.finfo(np.longdouble).eps >= np.finfo(np.float64).eps / 100, reason="no extended precision")
def test_two_thirds_power_matches_the_cube_root_to_rounding():
    rng = np.random.default_rng(3)
    # every exponent the seeded iteration serves, the fallback either side, and Cochran-Banner's range
    x = np.concatenate([np.exp(rng.uniform(np.log(1e-300), np.log(1e300), 20000)), rng.uniform(0, 1, 20000),
                        [1e-100, 1e100, 0.125, 1.0, 5e-324]])
    # the reference in extended precision: squared in double, cbrt(x)^2 itself would be
    # off by up to two roundings, as much as the error measured
    exact = np.cbrt(x.astype(np.longdouble)) ** 2
    worst = max(abs(np.longdouble(two_thirds_power(v)) / r - 1.0) for v, r in zip(x, exact))
    assert worst < 1e-15


@pytest.mark.parametrize("x, expected", [(0.0, 0.0), (-1.0, 0.0), (0.125, 0.25), (8.0, 4.0)])
def test_two_thirds_power_at_worked_values(x, expected):
    assert two_thirds_power(x) == pytest.approx(expected, rel=1e-15, abs=0.0)


def test_two_thirds_power_keeps_nan():
    assert np.isnan(two_thirds_power(np.nan))
