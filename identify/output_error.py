"""Output-error maximum likelihood: Gauss–Newton with Levenberg–Marquardt damping.

For measurements z_s(i) of signals s, model outputs y_s(i; θ) and Gaussian white
measurement noise of unknown variances R_s (independent between signals), the
negative log-likelihood with R maximised out is (Morelli & Klein, *Aircraft System
Identification*, ch. 6)

    J(θ) = ½ Σ_s N_s · ln R̂_s(θ),   R̂_s(θ) = (1/N_s) Σ_i v_s(i)²,   v = z − y(θ).

Each iteration holds R at its current estimate R̂ (the noise covariance estimated in
the loop, the weights 1/R̂_s per signal) and takes the damped Gauss–Newton step

    (M + λ·diag M) Δθ = g,   M = Σ_s S_sᵀ S_s / R̂_s,   g = Σ_s S_sᵀ v_s / R̂_s,

clipped to the bounds. A step that lowers J is kept and λ divided by 10; one that
does not (or leaves the model's domain) is retried with λ × 10. The estimate has
converged when the proposed Gauss–Newton step is statistically nothing: its length in
units of the Cramér–Rao covariance, √(Δθᵀ M Δθ), below ``tolerance`` (default 0.01;
the predicted decrease of J is half its square). When no damped step lowers J (λ
above 1e10) at a point whose Gauss–Newton step is below ten times that, the minimum
has been reached to the precision of the finite differences: converged too. Else it
fails there, or after ``max_iterations``; the result says which.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import uncertainty
from .response import ModelRunError, Predicted, Problem

#: Damping at the start, its growth on a refused step, and where the search gives up.
LAMBDA_START = 1e-3
LAMBDA_FACTOR = 10.0
LAMBDA_MAX = 1e10


@dataclass
class Estimate:
    """The result of an identification.

    Attributes
    ----------
    names, units : list of str
        The free parameters and their SI units.
    values : ndarray
        Estimates [SI].
    std : ndarray
        Standard deviations: the Cramér–Rao bounds corrected for coloured residuals.
    crb : ndarray
        The uncorrected Cramér–Rao bounds (white residuals assumed).
    covariance, correlation : ndarray
        The corrected covariance and its correlation matrix.
    noise_std : dict
        Estimated noise standard deviation per signal (√R̂_s, SI).
    residual_rms : dict
        RMS of the residuals per signal (SI).
    iterations : int
        Accepted steps.
    converged : bool
    reason : str
        Why the iteration stopped.
    runs : int
        Model runs taken.
    history : list of dict
        Per iteration: ``cost``, ``lambda``, ``values``, ``noise_std``.
    warnings : list of str
        Poorly separated pairs, parameters at a bound, no convergence.
    start : ndarray
        Start values.
    predicted : dict
        The model's signals at the estimate (at the sample times).
    bounds : str
        What ``std`` accounts for: the coloured residuals, or the sensors' noise and a
        turbulence of given intensity (:mod:`.process_noise`).
    """

    names: list
    units: list
    values: np.ndarray
    std: np.ndarray
    crb: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    noise_std: dict
    residual_rms: dict
    iterations: int
    converged: bool
    reason: str
    runs: int
    history: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    start: np.ndarray | None = None
    predicted: dict = field(default_factory=dict)
    bounds: str = "Cramer-Rao bounds corrected for coloured residuals"

    def as_dict(self) -> dict:
        """The JSON form: estimates (value, std, unit), correlation, names, residual RMS,
        iterations, converged (SI)."""
        return {
            "estimates": {n: {"value": float(v), "std": float(s), "unit": u}
                          for n, v, s, u in zip(self.names, self.values, self.std, self.units)},
            "correlation": [[float(x) for x in row] for row in self.correlation],
            "names": list(self.names),
            "residual_rms": {k: float(v) for k, v in self.residual_rms.items()},
            "iterations": int(self.iterations),
            "converged": bool(self.converged),
        }


def _residuals(problem: Problem, predicted: Predicted) -> dict:
    return {n: problem.measured[n] - predicted.values[n] for n in problem.signals}


def _noise(residuals: dict, fixed: dict) -> dict:
    return {n: (fixed[n] ** 2 if n in fixed else max(float(np.mean(v * v)), 1e-300))
            for n, v in residuals.items()}


def _cost(residuals: dict, fixed: dict) -> float:
    """J = ½ Σ N_s ln R̂_s (a signal of fixed noise σ: ½ Σ v²/σ²)."""
    total = 0.0
    for n, v in residuals.items():
        if n in fixed:
            total += 0.5 * float(np.sum(v * v)) / fixed[n] ** 2
        else:
            total += 0.5 * len(v) * np.log(max(float(np.mean(v * v)), 1e-300))
    return total


def output_error(problem: Problem, *, max_iterations: int = 30, tolerance: float = 0.01,
                 fixed_noise: dict | None = None, turbulence: float = 0.0,
                 realisations: int | None = None, progress=None) -> Estimate:
    """Estimate the free parameters of ``problem`` by output-error maximum likelihood.

    Parameters
    ----------
    problem : Problem
        Model, free parameters (their start values) and measurements.
    max_iterations : int
        Most accepted steps.
    tolerance : float
        Converged when the proposed step's length in bound units, √(Δθᵀ M Δθ), is
        below this.
    fixed_noise : dict, optional
        Signal → noise standard deviation [SI] to hold fixed instead of estimating it.
    turbulence : float
        Dryden vertical intensity σ_w [m/s] of the test's turbulence: the bounds then
        hold the response to it, from the model (:mod:`.process_noise`); 0: the
        coloured-residual correction (:mod:`.uncertainty`).
    realisations : int, optional
        Turbulence histories the bounds average (default
        :data:`.process_noise.REALISATIONS`).
    progress : callable, optional
        Called with a line of text per iteration.

    Returns
    -------
    Estimate

    Raises
    ------
    ModelRunError
        The model cannot run at the start values.
    """
    fixed = dict(fixed_noise or {})
    say = progress or (lambda _: None)
    theta = problem.start.astype(float)
    low, high = problem.low, problem.high
    predicted, sens = problem.sensitivities(theta)
    residuals = _residuals(problem, predicted)
    cost = _cost(residuals, fixed)
    lam = LAMBDA_START
    history, converged, reason, iterations = [], False, "", 0
    while True:
        noise = _noise(residuals, fixed)
        m = uncertainty.fisher(sens, noise)
        g = sum(s.T @ residuals[n] / noise[n] for n, s in sens.items())
        m_inv = np.linalg.pinv(m)
        history.append({"cost": cost, "lambda": lam, "values": theta.tolist(),
                        "noise_std": {n: float(np.sqrt(r)) for n, r in noise.items()}})
        say(f"iteration {iterations}: J = {cost:.6f}, "
            + ", ".join(f"{f.name} = {v:.6g}" for f, v in zip(problem.free, theta)))
        gn_step = np.clip(theta + m_inv @ g, low, high) - theta
        length = float(np.sqrt(max(gn_step @ m @ gn_step, 0.0)))
        if length <= tolerance:
            converged, reason = True, (f"the Gauss-Newton step is {length:.2g} of the "
                                       f"Cramer-Rao bounds (below {tolerance:g})")
            break
        if iterations >= max_iterations:
            reason = f"no convergence in {max_iterations} iterations"
            break
        accepted = False
        while lam <= LAMBDA_MAX:
            step = np.linalg.solve(m + lam * np.diag(np.diag(m)), g)
            trial = np.clip(theta + step, low, high)
            try:
                trial_cost = _cost(_residuals(problem, problem.predict(trial)), fixed)
            except ModelRunError:
                trial_cost = np.inf
            if trial_cost < cost:
                accepted = True
                lam = max(lam / LAMBDA_FACTOR, 1e-12)
                break
            lam *= LAMBDA_FACTOR
        if not accepted and length <= 10 * tolerance:
            converged, reason = True, (f"no step lowers the cost, and the Gauss-Newton step "
                                       f"is {length:.2g} of the bounds: the minimum to the "
                                       "precision of the finite differences")
            break
        if not accepted:
            reason = ("no step lowers the cost (Levenberg-Marquardt damping above "
                      f"{LAMBDA_MAX:g}): a local minimum at a bound, or a model that "
                      "cannot fit the data")
            break
        theta = trial
        iterations += 1
        predicted, sens = problem.sensitivities(theta)
        residuals = _residuals(problem, predicted)
        cost = _cost(residuals, fixed)
    noise = _noise(residuals, fixed)
    if turbulence:
        from . import process_noise
        count = realisations or process_noise.REALISATIONS
        say(f"bounds under turbulence: {count} Dryden histories of sigma_w = "
            f"{turbulence:g} m/s through the model")
        crb_cov, cov = process_noise.covariances(problem, theta, sens, residuals, noise,
                                                 turbulence, count)
        bounds = (f"Cramer-Rao bounds with the sensors' noise and Dryden turbulence of "
                  f"sigma_w = {turbulence:g} m/s ({count} histories through the model)")
    else:
        crb_cov, cov = uncertainty.covariances(sens, residuals, noise)
        bounds = Estimate.bounds
    names = [f.name for f in problem.free]
    rho = uncertainty.correlation(cov)
    warnings = uncertainty.poorly_separated(names, rho)
    for f, v in zip(problem.free, theta):
        if v <= f.low or v >= f.high:
            warnings.append(f"{f.name} = {v:g} is at its bound ({f.low:g} .. {f.high:g}): "
                            "its bound is not a Cramer-Rao bound")
    if not converged:
        warnings.append(f"not converged: {reason}")
    return Estimate(
        names=names, units=[f.unit for f in problem.free], values=theta,
        std=np.sqrt(np.clip(np.diag(cov), 0.0, None)),
        crb=np.sqrt(np.clip(np.diag(crb_cov), 0.0, None)), covariance=cov, correlation=rho,
        noise_std={n: float(np.sqrt(r)) for n, r in noise.items()},
        residual_rms={n: float(np.sqrt(np.mean(v * v))) for n, v in residuals.items()},
        iterations=iterations, converged=converged, reason=reason, runs=problem.runs,
        history=history, warnings=warnings, start=problem.start,
        predicted=predicted.values, bounds=bounds)
