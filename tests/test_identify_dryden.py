"""The Dryden generator against MIL-F-8785C's closed forms: scale lengths and
intensities by altitude, and the variance, autocorrelation and PSD of the histories."""

import math

import numpy as np
import pytest
from scipy.signal import welch

from parafmu.identify.dryden import dryden_wind, psd, scales

FT = 0.3048


def test_low_altitude_scales_and_intensities():
    # 500 ft: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_u/sigma_w = 1/(...)^0.4
    base = 0.177 + 0.000823 * 500.0
    lengths, sigmas = scales(500.0 * FT, 2.0)
    assert lengths == pytest.approx([500 / base ** 1.2 * FT, 500 / base ** 1.2 * FT, 500 * FT],
                                    rel=1e-12)
    assert lengths[0] == pytest.approx(287.9, abs=0.1)       # 944.6 ft, worked by hand
    assert sigmas == pytest.approx([2 / base ** 0.4, 2 / base ** 0.4, 2.0], rel=1e-12)


def test_medium_altitude_is_isotropic_at_1750_ft_and_joins_linearly():
    lengths, sigmas = scales(5000.0 * FT, 1.5)
    assert lengths == pytest.approx([1750 * FT] * 3) and sigmas == pytest.approx([1.5] * 3)
    low, _ = scales(1000.0 * FT, 1.0)
    mid, _ = scales(1500.0 * FT, 1.0)
    assert mid == pytest.approx(0.5 * (low + 1750 * FT), rel=1e-12)


@pytest.mark.parametrize("axis, component", [(0, "u"), (2, "w")])
def test_histories_have_the_closed_form_variance_autocorrelation_and_spectrum(axis, component):
    sigma, speed, dt, n = 1.3, 200.0, 0.05, 2 ** 16
    h = 5000.0 * FT                                   # isotropic: L = 533.4 m
    length = 1750 * FT
    times = np.arange(n) * dt
    wind = dryden_wind(times, h, speed, sigma, np.random.default_rng(7))[:, axis]
    assert np.var(wind) == pytest.approx(sigma ** 2, rel=0.1)
    tau = length / speed                              # 2.7 s; the record is 1230 tau long
    for lag_s in (0.5, 1.5, 4.0):
        k = int(round(lag_s / dt))
        measured = np.mean(wind[:-k] * wind[k:])
        x = lag_s / tau
        expected = sigma ** 2 * (math.exp(-x) if component == "u" else (1 - x / 2) * math.exp(-x))
        assert measured == pytest.approx(expected, abs=0.08 * sigma ** 2)
    f, p = welch(wind, fs=1 / dt, nperseg=2 ** 13)
    band = (f > 0.02) & (f < 4.0)
    closed = 2 * math.pi * psd(component, 2 * math.pi * f[band], sigma, length, speed)
    ratio = p[band] / closed
    # log-spaced bands of Welch estimates, each within 15 % of the closed form
    edges = np.geomspace(0.02, 4.0, 8)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f[band] >= lo) & (f[band] < hi)
        assert np.mean(ratio[sel]) == pytest.approx(1.0, abs=0.15), (lo, hi)


def test_seeded_and_zero_intensity():
    t = np.arange(100) * 0.1
    a = dryden_wind(t, 300.0, 10.0, 1.0, np.random.default_rng(1))
    b = dryden_wind(t, 300.0, 10.0, 1.0, np.random.default_rng(1))
    assert np.array_equal(a, b)
    assert not dryden_wind(t, 300.0, 10.0, 0.0, np.random.default_rng(1)).any()
