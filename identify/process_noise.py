"""Bounds of an output-error estimate from a turbulent drop: the residuals' covariance
taken from the model and a turbulence spectrum, not from the residuals alone.

To first order the output-error estimate errs by

    θ̂ − θ = M⁻¹ Σ_s S_sᵀ e_s / R_s,   M = Σ_s S_sᵀ S_s / R_s,

with e_s what the model at the truth does not explain in signal s, S_s its
sensitivities and R_s the noise variance estimated in the loop (the weights). In a
turbulent drop e = n + δy: the sensors' white noise n (variance R_n,s) and δy, the
system's response to the turbulent wind, which the model without turbulence misses.
δy is coloured over the turbulence's correlation time, which at altitude is longer
than a drop (Dryden's 533 m scale at a 10 m/s descent: 51 s, against a 45 s record), so
the residuals cannot show its autocorrelation, and the coloured-residual correction of
:mod:`.uncertainty` falls short (measured on the 13° wind-aerodynamics drop at
σ_w = 0.1 m/s: the drag coefficient's error 10 to 100 of its corrected bounds).
With the turbulence's spectrum given (Dryden, :mod:`.dryden`, vertical intensity σ_w),
the covariance is

    Cov(θ̂) = M⁻¹ [ Σ_s R_n,s S_sᵀ S_s / R_s²  +  E(g gᵀ) ] M⁻¹,   g = Σ_s S_sᵀ δy_s / R_s,

the sandwich of Morelli & Klein (*Aircraft System Identification*, §6.5) with the
residual covariance R_n I + E(δy δyᵀ) of the model rather than of the residuals. E(g gᵀ)
is the mean over K Dryden histories along the identified model's path (canopy 1's
altitude and airspeed), each run through the model at θ̂ with the history as its
``wind.*`` input, δy_s = y_s(θ̂, wind) − y_s(θ̂, none) at the sample times: the
response's nonlinearity, its cross-correlation between signals and the spectrum's
change with altitude are all kept. The mean of K outer products has a relative
spread of about √(2/K) in a variance: K = 32 gives bounds to about 12 %. R_n,s is
estimated from the residuals' first differences, ½·mean((v(i+1) − v(i))²): the
turbulence's response is smooth between samples at a sensor's rate, the noise is not.

The Dryden histories are drawn from their own seeded stream: the same test, model and
seed give the same bounds.
"""

from __future__ import annotations

import numpy as np

from . import uncertainty
from .dryden import dryden_winds
from .response import communication_steps
from .synthetic import path_of

#: Dryden histories averaged for E(g gᵀ) by default.
REALISATIONS = 32


def measurement_noise(residuals: dict) -> dict:
    """R_n,s = ½ mean((v(i+1) − v(i))²) of each signal's residuals (white noise
    variance, the slowly varying part removed)."""
    return {n: max(0.5 * float(np.mean(np.diff(v) ** 2)), 1e-300) if len(v) > 1
            else float(np.mean(v * v)) for n, v in residuals.items()}


def turbulence_bracket(problem, theta, sens: dict, noise: dict, sigma_w: float,
                       realisations: int = REALISATIONS, seed: int = 0) -> np.ndarray:
    """E(g gᵀ) (module text) from ``realisations`` Dryden histories of intensity
    ``sigma_w`` [m/s] run through ``problem``'s model at ``theta``."""
    steps = communication_steps(problem.stop, problem.step)
    time, altitude, airspeed = path_of(problem.parameters(theta), steps * problem.step,
                                       problem.step)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 8785]))
    winds = dryden_winds(time, altitude, airspeed, sigma_w, rng, int(realisations))
    still = problem.wind_response(theta, np.zeros((steps, 3)))
    total = np.zeros((len(theta), len(theta)))
    for wind in winds:   # row k of a history is the input held over step k
        moved = problem.wind_response(theta, wind[:steps])
        g = sum(s.T @ (moved.values[n] - still.values[n]) / noise[n] for n, s in sens.items())
        total += np.outer(g, g)
    return total / int(realisations)


def covariances(problem, theta, sens: dict, residuals: dict, noise: dict, sigma_w: float,
                realisations: int = REALISATIONS, seed: int = 0
                ) -> tuple[np.ndarray, np.ndarray]:
    """(Cramér–Rao covariance M⁻¹, the covariance under turbulence of intensity
    ``sigma_w`` [m/s], module text)."""
    if not realisations >= 2:
        raise ValueError(f"realisations = {realisations}: accepted at least 2")
    m_inv = np.linalg.pinv(uncertainty.fisher(sens, noise))
    white = measurement_noise(residuals)
    bracket = sum(white[n] * s.T @ s / noise[n] ** 2 for n, s in sens.items())
    bracket = bracket + turbulence_bracket(problem, theta, sens, noise, sigma_w,
                                           realisations, seed)
    cov = m_inv @ bracket @ m_inv
    return m_inv, 0.5 * (cov + cov.T)
