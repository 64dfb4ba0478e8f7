"""The coloured-residual correction against the closed-form variance of a sample mean
of AR(1) noise, and the white-noise case against the Cramér-Rao bound."""

import numpy as np

from parafmu.identify.uncertainty import correlation, covariances, poorly_separated


def test_correction_gives_the_variance_of_the_mean_of_ar1_noise():
    """A constant (sensitivity 1) from AR(1) residuals v_k = phi v_(k-1) + e_k:
    Var(mean) = (sigma_v^2 / N) (1 + phi) / (1 - phi) to O(1/N^2), a textbook result.
    The all-lag sum of Morelli & Klein gives almost nothing here (the residual's
    biased autocorrelation sums to 0): the truncated, tapered sum must not."""
    rng = np.random.default_rng(3)
    n, phi = 20000, 0.8
    e = rng.standard_normal(n)
    v = np.empty(n)
    v[0] = e[0] / np.sqrt(1 - phi ** 2)
    for k in range(1, n):
        v[k] = phi * v[k - 1] + e[k]
    v -= v.mean()
    noise = {"s": float(np.mean(v * v))}
    white, coloured = covariances({"s": np.ones((n, 1))}, {"s": v}, noise)
    assert abs(white[0, 0] / (noise["s"] / n) - 1) < 1e-12
    ratio = coloured[0, 0] / white[0, 0]
    assert abs(ratio / ((1 + phi) / (1 - phi)) - 1) < 0.2, ratio


def test_correction_gives_the_variance_of_a_slope_with_ar1_noise():
    # a regressor x_k = sin(2 pi k / P), slow against the noise correlation time:
    # Var(b) ~ (sigma^2 / sum x^2) (1 + phi) / (1 - phi) for P >> 1 / (1 - phi)
    rng = np.random.default_rng(5)
    n, phi, period = 40000, 0.7, 4000
    e = rng.standard_normal(n)
    v = np.empty(n)
    v[0] = e[0] / np.sqrt(1 - phi ** 2)
    for k in range(1, n):
        v[k] = phi * v[k - 1] + e[k]
    x = np.sin(2 * np.pi * np.arange(n) / period)[:, None]
    noise = {"s": 1.0 / (1 - phi ** 2)}           # the AR(1) process variance
    white, coloured = covariances({"s": x}, {"s": v}, noise)
    assert abs(white[0, 0] * float(x[:, 0] @ x[:, 0]) / noise["s"] - 1) < 1e-12
    ratio = coloured[0, 0] / white[0, 0]
    assert abs(ratio / ((1 + phi) / (1 - phi)) - 1) < 0.25, ratio


def test_white_residuals_leave_the_bound_nearly_unchanged():
    rng = np.random.default_rng(8)
    n = 5000
    s = np.column_stack([np.sin(np.arange(n) / 50.0), np.cos(np.arange(n) / 170.0)])
    v = 0.3 * rng.standard_normal(n)
    white, coloured = covariances({"a": s}, {"a": v}, {"a": 0.09})
    assert np.all(np.abs(np.diag(coloured) / np.diag(white) - 1) < 0.3)


def test_correlation_warning_names_the_pair():
    cov = np.array([[1.0, 0.99], [0.99, 1.0]])
    rho = correlation(cov)
    (text,) = poorly_separated(["chute.CN_alpha", "chute.CN_alphadot"], rho)
    assert "chute.CN_alpha and chute.CN_alphadot" in text and "+0.990" in text
