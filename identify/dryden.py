"""Dryden turbulence (MIL-F-8785C §3.7.2; MIL-HDBK-1797 App. A, the same forms): scales,
intensities and spectra by altitude, and a seeded generator of wind histories.

Spectra (one-sided in the temporal frequency ω [rad/s], ∫₀^∞ Φ dω = σ²; V the speed
that carries the frozen field past the body, L the scale length)::

    Φ_u(ω) = σ_u² (2 L_u / (π V)) / (1 + (L_u ω / V)²)
    Φ_v(ω) = σ_v² (L_v / (π V)) (1 + 3 (L_v ω / V)²) / (1 + (L_v ω / V)²)²   (w alike)

realised by the forming filters, driven by unit white noise (two-sided PSD 1)::

    H_u(s) = σ_u √(2 τ_u) / (1 + τ_u s),
    H_v(s) = σ_v √(τ_v) (1 + √3 τ_v s) / (1 + τ_v s)²,   τ = L / V.

Scales and intensities, altitude h in ft (the handbook's units; converted here):

* low altitude, h < 1000 ft: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2;
  σ_w = 0.1 W20, σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4;
* medium/high altitude, h ≥ 2000 ft: L_u = L_v = L_w = 1750 ft, isotropic σ;
* 1000 … 2000 ft: linear in h between the two (as the handbook says).

The intensity given is σ_w [m/s], the vertical RMS: at low altitude that is
W20 = 10 σ_w (σ_w = 0.1 W20); above 2000 ft it is the isotropic σ (the handbook's
"light", "moderate", "severe" are about 1, 2 and 4 m/s there: its Fig. 10 curves of
exceedance probability 1e-2, 1e-3, 1e-5 near 5000 ft). The low-altitude lengths are
floored at 10 ft (the handbook's lowest altitude).

Axes: the low-altitude model's u, v are horizontal (along and across the mean wind)
and w vertical; here u is North, v East, w Down (take North along the mean wind).
Each filter is discretised exactly for a step held constant in τ and σ (the
matrix exponential, and the noise covariance by Van Loan's method), its state
started from its stationary distribution; τ and σ follow the altitude and speed of
the path step by step. Dryden's forms assume a V well above σ (Taylor's frozen
field); a parachute's descent rate meets that only roughly, which this model accepts
as the handbook's standard practice.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from ..model.report_units import FT

#: Below this altitude the low-altitude forms; above HIGH the medium/high ones [ft].
LOW_FT, HIGH_FT = 1000.0, 2000.0
#: Medium/high altitude scale length [ft].
HIGH_SCALE_FT = 1750.0
#: Lowest altitude of the low-altitude forms [ft].
FLOOR_FT = 10.0


def scales(h: float, sigma_w: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale lengths (L_u, L_v, L_w) [m] and intensities (σ_u, σ_v, σ_w) [m/s] at
    altitude h [m] for the vertical intensity ``sigma_w`` [m/s] (module text)."""
    hf = max(h / FT, FLOOR_FT)

    def low(hf):
        base = 0.177 + 0.000823 * hf
        lengths = np.array([hf / base ** 1.2, hf / base ** 1.2, hf]) * FT
        ratio = 1.0 / base ** 0.4
        return lengths, np.array([ratio, ratio, 1.0]) * sigma_w

    high = (np.full(3, HIGH_SCALE_FT * FT), np.full(3, sigma_w))
    if hf < LOW_FT:
        return low(hf)
    if hf >= HIGH_FT:
        return high
    x = (hf - LOW_FT) / (HIGH_FT - LOW_FT)
    (l0, s0), (l1, s1) = low(LOW_FT), high
    return (1 - x) * l0 + x * l1, (1 - x) * s0 + x * s1


def psd(component: str, omega, sigma: float, length: float, speed: float) -> np.ndarray:
    """The one-sided Dryden PSD Φ(ω) [(m/s)²·s/rad] of ``component`` (u, v or w)."""
    x = (length * np.asarray(omega, float) / speed) ** 2
    if component == "u":
        return sigma ** 2 * 2 * length / (math.pi * speed) / (1 + x)
    return sigma ** 2 * length / (math.pi * speed) * (1 + 3 * x) / (1 + x) ** 2


def _filter(component: str, tau: float):
    """(A, B, C) of the unit-σ forming filter (output C x, input unit white noise)."""
    if component == "u":
        return (np.array([[-1.0 / tau]]), np.array([[1.0]]),
                np.array([[math.sqrt(2.0 * tau) / tau]]))
    a = np.array([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]])
    b = np.array([[0.0], [1.0]])
    c = math.sqrt(tau) * np.array([[1.0 / tau ** 2, math.sqrt(3.0) / tau]])
    return a, b, c


def _discrete(a, b, dt):
    """Exact zero-order discretisation of dx = A x dt + B dW: (Φ, chol(Q))."""
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n], block[:n, n:], block[n:, n:] = -a, b @ b.T, a.T
    e = expm(block * dt)
    phi = e[n:, n:].T
    q = phi @ e[:n, n:]
    q = 0.5 * (q + q.T)
    return phi, np.linalg.cholesky(q + 1e-300 * np.eye(n))


def _path_filters(times, altitude, speed, sigma_w: float, axis: int, component: str):
    """Per step of the path: (Φ, chol Q, C, σ) of the component's discretised filter,
    and the Cholesky factor of its stationary covariance at the first step."""
    dt = times[1] - times[0] if len(times) > 1 else 1.0
    cache, steps, first = {}, [], None
    for k in range(len(times)):
        lengths, sigmas = scales(altitude[k], sigma_w)
        tau = lengths[axis] / max(speed[k], 1e-3)
        # τ is taken on a grid of 1e-3 relative steps (the filter of each discretised
        # once): a path's slowly changing speed and altitude reuse a few filters
        key = round(math.log(tau) * 1e3)
        tau = math.exp(key * 1e-3)
        if key not in cache:
            a, b, c = _filter(component, tau)
            phi, chol = _discrete(a, b, dt)
            p = solve_continuous_lyapunov(a, -b @ b.T)
            cache[key] = (phi.tolist(), chol.tolist(), c[0].tolist(),
                          np.linalg.cholesky(p + 1e-300 * np.eye(len(p))).tolist())
        phi, chol, c, start = cache[key]
        steps.append((phi, chol, c, float(sigmas[axis])))
        first = start if first is None else first
    return steps, first


def _path(times, altitude, speed):
    times = np.asarray(times, float)
    return (times, np.broadcast_to(np.asarray(altitude, float), times.shape),
            np.broadcast_to(np.asarray(speed, float), times.shape))


def dryden_wind(times, altitude, speed, sigma_w: float, rng) -> np.ndarray:
    """A Dryden wind history along a path.

    Parameters
    ----------
    times : array_like, shape (K,)
        Equally spaced times [s].
    altitude : array_like, shape (K,) or scalar
        The path's altitude [m] at those times.
    speed : array_like, shape (K,) or scalar
        Its speed through the air [m/s] (carries the frozen field past it).
    sigma_w : float
        Vertical intensity σ_w [m/s] (module text).
    rng : numpy.random.Generator
        The random stream (seeded by the caller).

    Returns
    -------
    ndarray, shape (K, 3)
        Wind (N, E, D) [m/s]: u, v, w.
    """
    times, altitude, speed = _path(times, altitude, speed)
    out = np.zeros((len(times), 3))
    if sigma_w == 0.0 or len(times) == 0:
        return out
    for axis, component in enumerate("uvw"):
        steps, start = _path_filters(times, altitude, speed, sigma_w, axis, component)
        noise = rng.standard_normal((len(times), 2))
        column = out[:, axis]
        # stationary start
        x = [sum(start[i][j] * noise[0, j] for j in range(len(start)))
             for i in range(len(start))]
        noise[0] = rng.standard_normal(2)
        for k, (phi, chol, c, sigma) in enumerate(steps):
            if len(x) == 1:
                column[k] = sigma * c[0] * x[0]
                x = [phi[0][0] * x[0] + chol[0][0] * noise[k, 0]]
            else:
                column[k] = sigma * (c[0] * x[0] + c[1] * x[1])
                n0, n1 = noise[k]
                x = [phi[0][0] * x[0] + phi[0][1] * x[1] + chol[0][0] * n0,
                     phi[1][0] * x[0] + phi[1][1] * x[1] + chol[1][0] * n0 + chol[1][1] * n1]
    return out


def dryden_winds(times, altitude, speed, sigma_w: float, rng, count: int) -> np.ndarray:
    """``count`` independent Dryden histories along one path at once (the filters of
    the path computed once; a stream of its own, not :func:`dryden_wind`'s draws).

    Returns
    -------
    ndarray, shape (count, K, 3)
        Wind (N, E, D) [m/s].
    """
    times, altitude, speed = _path(times, altitude, speed)
    out = np.zeros((count, len(times), 3))
    if sigma_w == 0.0 or len(times) == 0:
        return out
    for axis, component in enumerate("uvw"):
        steps, start = _path_filters(times, altitude, speed, sigma_w, axis, component)
        order = len(start)
        noise = rng.standard_normal((len(times), order, count))
        x = np.asarray(start) @ rng.standard_normal((order, count))   # stationary start
        for k, (phi, chol, c, sigma) in enumerate(steps):
            out[:, k, axis] = sigma * (np.asarray(c) @ x)
            x = np.asarray(phi) @ x + np.asarray(chol) @ noise[k]
    return out
