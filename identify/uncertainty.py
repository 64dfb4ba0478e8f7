"""Parameter uncertainty of an output-error estimate: Cramér–Rao bounds, their
coloured-residual correction, correlations.

With residuals v_s(i) = z_s(i) − y_s(i) of each signal s (N_s samples, noise variance
R_s, sensitivities S_s = ∂y_s/∂θ, N_s × p), the Fisher information is

    M = Σ_s S_sᵀ S_s / R_s,

and the Cramér–Rao bounds σ_j = √(M⁻¹)_jj hold when the residuals are white. Output
error leaves coloured residuals whenever the model misses something (turbulence,
unmodelled dynamics); then (Morelli & Klein, *Aircraft System Identification*, 2nd
ed., §6.5, the output-error form of their eq. for the equation-error case of §5.2)

    Cov(θ̂) = M⁻¹ [ Σ_s Σ_i Σ_j S_s(i)ᵀ R_vv,s(i − j) S_s(j) / R_s² ] M⁻¹,

R_vv,s(k) = (1/N_s) Σ_i v_s(i) v_s(i + k) the biased estimate of the residual
autocorrelation. For white residuals R_vv,s(k) ≈ R_s δ_k and the bracket is M again.

Over *all* lags the sum fails for slowly varying sensitivities: the biased
autocorrelation of a residual with zero mean sums to (Σ v)²/N = 0 over all lags, so
for a constant sensitivity (a bias, a drag coefficient seen in a steady descent) the
bracket tends to nothing (measured: 0.08 of the true variance for AR(1) noise of
φ = 0.8, tests/test_identify_uncertainty.py). The sum is therefore truncated and
tapered as in the Newey–West estimator: lags beyond L get no weight and those within
the Bartlett weight 1 − |k|/(L + 1), with L five times the first lag at which the
residual's autocorrelation falls inside the white-noise band |ρ| < 2/√N (so white
residuals use one or two lags and turbulence-coloured ones their correlation time's
worth). The signals' cross-correlations are neglected (each sensor's noise is its
own; signals sampled at different rates share no lag grid); each signal's samples are
taken as equally spaced (its sensor's rate). The double sum is computed as Sᵀ(T S)
with T the Toeplitz matrix of R_vv,s, its product by FFT convolution
(O(N log N) per parameter).

The correlation matrix is Cov_jk / (σ_j σ_k); two parameters with |ρ| > 0.95 are not
separately identifiable from the data (SIDPAC's and Morelli & Klein's rule of thumb).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import fftconvolve

#: |correlation| above which two parameters are flagged as not separately identifiable.
CORRELATION_LIMIT = 0.95


def fisher(sens: dict, noise: dict) -> np.ndarray:
    """M = Σ_s S_sᵀ S_s / R_s (``noise`` the variances R_s by signal)."""
    return sum(s.T @ s / noise[n] for n, s in sens.items())


def autocorrelation(v: np.ndarray) -> np.ndarray:
    """The biased autocorrelation estimate over all lags −(N−1) … N−1 (length 2N − 1)."""
    n = len(v)
    return fftconvolve(v, v[::-1], mode="full") / n


#: Truncation lag = this times the first lag inside the white-noise band.
LAG_FACTOR = 5


def truncation_lag(r: np.ndarray) -> int:
    """L for the autocorrelation ``r`` over all lags (length 2N − 1): LAG_FACTOR times
    the first lag whose |ρ| < 2/√N, at most N − 1."""
    n = (len(r) + 1) // 2
    rho = r[n - 1:] / r[n - 1] if r[n - 1] > 0 else np.zeros(n)
    inside = np.flatnonzero(np.abs(rho[1:]) < 2.0 / np.sqrt(n))
    first = int(inside[0]) + 1 if len(inside) else n - 1
    return min(n - 1, LAG_FACTOR * first)


def coloured_bracket(sens: dict, residuals: dict, noise: dict) -> np.ndarray:
    """Σ_s S_sᵀ T(w·R_vv,s) S_s / R_s² (the bracket of the corrected covariance, its
    autocorrelation truncated and tapered: module text)."""
    total = 0.0
    for n, s in sens.items():
        v = residuals[n]
        r = autocorrelation(v)
        lag = truncation_lag(r)
        k = np.abs(np.arange(len(r)) - (len(v) - 1))
        r = np.where(k <= lag, r * (1.0 - k / (lag + 1.0)), 0.0)
        ts = fftconvolve(r[:, None], s, mode="full", axes=0)[len(v) - 1:2 * len(v) - 1]
        total = total + s.T @ ts / noise[n] ** 2
    return total


def covariances(sens: dict, residuals: dict, noise: dict) -> tuple[np.ndarray, np.ndarray]:
    """(Cramér–Rao covariance M⁻¹, coloured-residual corrected covariance)."""
    m = fisher(sens, noise)
    m_inv = np.linalg.pinv(m)
    corrected = m_inv @ coloured_bracket(sens, residuals, noise) @ m_inv
    return m_inv, 0.5 * (corrected + corrected.T)


def correlation(cov: np.ndarray) -> np.ndarray:
    """The correlation matrix of a covariance (0 where a variance is 0)."""
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = cov / np.outer(sd, sd)
    rho[~np.isfinite(rho)] = 0.0
    np.fill_diagonal(rho, 1.0)
    return rho


def poorly_separated(names, rho: np.ndarray, limit: float = CORRELATION_LIMIT) -> list[str]:
    """Warnings for the pairs of parameters with |correlation| > ``limit``."""
    out = []
    for j in range(len(names)):
        for k in range(j + 1, len(names)):
            if abs(rho[j, k]) > limit:
                out.append(f"{names[j]} and {names[k]} are not separately identifiable "
                           f"from these data: correlation {rho[j, k]:+.3f} (|r| > {limit})")
    return out
