"""One call from a drop test to estimates: :func:`identify`.

``method="oe"`` (default) is output-error maximum likelihood (:mod:`.output_error`)
started from equation-error values where those are available (:mod:`.least_squares`:
the canopy's shared C_A, C_Nα, C_Nα̇, C_N0, α_trim from the load's accelerometers or
canopy tracks), else from the case's values. With ``start="auto"`` the normal-force
coefficients of equation error are used only where its regression explains at least
half the measured normal force's variance (R² ≥ 0.5, :data:`MIN_R2`): with the wind
aerodynamics a light canopy's α stays within the noise of the kinematics (measured on
the 13° release: R² near 0, C_Nα ≈ 0.04 for 0.85) and the case's values are the better
start. ``method="ee"`` gives the equation-error
estimates alone, with their least-squares standard errors, and the model's residuals
at them.
"""

from __future__ import annotations

import numpy as np

from .data import TestData, check_signals
from .least_squares import SUPPORTED, EquationErrorUnavailable, equation_error
from .free import Free, resolve
from .output_error import Estimate, output_error
from .response import Problem
from . import uncertainty

#: Least share of the normal force's variance equation error must explain for its
#: C_N coefficients to be used as start values (``start="auto"``).
MIN_R2 = 0.5
#: The coefficients of equation error's normal-force regression.
NORMAL = ("chute.CN_alpha", "chute.CN_alphadot", "chute.CN0", "chute.alpha_trim")
#: Where the start values come from.
STARTS = ("auto", "ee", "case")


def identify(test: TestData, case, free, *, method: str = "oe", start: str = "auto",
             bounds=None, executor: str = "serial", workers: int = 2,
             max_iterations: int = 30, turbulence: float = 0.0,
             realisations: int | None = None, progress=None) -> Estimate:
    """Estimate model parameters from a drop test.

    Parameters
    ----------
    test : TestData
        The measurements (:func:`parafmu.identify.read_test`, :func:`simulate_test`).
    case : parafmu.model.cases.Case
        The model: its parameters (start values of the free ones) and its step.
    free : list of str
        Free parameters: ``chute.X`` (all canopies), ``chute[i].X``, ``group.X``
        (``capsule.inertia_yy`` of a rigid capsule), table cells
        (``capsule.attach[1].z``), ``bias.SIGNAL`` (see :mod:`parafmu.identify.free`).
    method : {"oe", "ee"}
        Output-error maximum likelihood, or equation-error least squares.
    start : {"auto", "ee", "case"}
        Start values of output error: equation error where it applies (``auto``: when
        it cannot, the case's values; ``ee``: it must), or the case's values.
    bounds : dict, optional
        Name → (low, high) [SI] narrowing a parameter's declared range.
    executor : {"threads", "processes", "serial"}
        Where the sensitivity runs go.
    workers : int
        Size of the pool.
    max_iterations : int
        Most output-error iterations.
    turbulence : float
        Dryden vertical intensity σ_w [m/s] of the turbulence the test flew through
        (output error): the bounds then include the response to it, computed through
        the model (:mod:`parafmu.identify.process_noise`); 0 (default): the bounds
        are corrected for coloured residuals only.
    realisations : int, optional
        Turbulence histories those bounds average (default 32: bounds to about 12 %).
    progress : callable, optional
        Receives a line of text per iteration.

    Returns
    -------
    Estimate

    Raises
    ------
    ValueError
        An unknown free parameter or option, one the model does not use (a rigid
        capsule's on a point capsule: :mod:`parafmu.identify.capsule`), data that do
        not fit the model (:class:`parafmu.identify.DataError`: also a signal the model
        holds at zero, a point capsule's attitude), equation error asked for where it
        does not apply.
    """
    if method not in ("oe", "ee"):
        raise ValueError(f"method = {method!r}: accepted oe (output error) or ee "
                         "(equation error)")
    if start not in STARTS:
        raise ValueError(f"start = {start!r}: accepted {', '.join(STARTS)}")
    if not (np.isfinite(turbulence) and turbulence >= 0.0):
        raise ValueError(f"turbulence = {turbulence!r}: accepted a finite sigma_w >= 0 [m/s]")
    if turbulence and method != "oe":
        raise ValueError("turbulence: the bounds under turbulence are output error's "
                         "(method = 'oe')")
    if realisations is not None and not (isinstance(realisations, int) and realisations >= 2):
        raise ValueError(f"realisations = {realisations!r}: accepted an integer >= 2")
    params = case.params
    check_signals(test, params.n_chutes)
    frees = resolve(params, free, test.names, bounds)
    if method == "ee":
        return _equation_error_estimate(test, case, frees, executor, workers)
    problem_params = params
    if start in ("auto", "ee"):
        wanted = [f.name for f in frees if f.name in SUPPORTED]
        try:
            result = equation_error(test, params, wanted) if wanted else None
        except EquationErrorUnavailable:
            if start == "ee":
                raise
            result = None
        values = dict(result.values) if result else {}
        if start == "auto" and result and not result.normal_r2 >= MIN_R2:
            values = {k: v for k, v in values.items() if k not in NORMAL}
            if progress:
                progress(f"equation error explains {result.normal_r2:.2f} of the normal "
                         f"force's variance (< {MIN_R2}): its C_N values are not used")
        frees = [_started(f, values.get(f.name)) for f in frees]
        if progress and values:
            progress("equation-error start values: " + ", ".join(
                f"{k} = {v:.6g}" for k, v in values.items()))
    problem = Problem(problem_params, frees, test, case.step, executor, workers)
    try:
        return output_error(problem, max_iterations=max_iterations, turbulence=turbulence,
                            realisations=realisations, progress=progress)
    finally:
        problem.close()


def identify_tests(tests, cases, free, *, bounds=None, executor: str = "serial",
                   workers: int = 2, max_iterations: int = 30, progress=None) -> Estimate:
    """Estimate model parameters from several drop tests at once (output error).

    Parameters
    ----------
    tests : list of TestData
    cases : Case or list of Case
        One case for all tests, or one per test (each drop's initial state).
    free : list of str
        Free parameters, as for :func:`identify`. The canopy's (``chute.CN_alpha``,
        ``chute.added_volume_normal`` …) are shared by all tests; ``init.*``,
        ``chute.init_*``, ``windfield.*``, ``atmosphere.*`` and ``bias.*`` are each
        test's own, reported as ``NAME@k`` (:mod:`parafmu.identify.experiments`).
    bounds, executor, workers, max_iterations, progress
        As for :func:`identify`. Start values are the cases' (a shared parameter's,
        the first case's).

    Returns
    -------
    Estimate
        Its signals (``residual_rms``, ``noise_std``, ``predicted``) are named
        ``k:signal``, k the test's number from 1.
    """
    from .experiments import experiments
    tests = list(tests)
    if not tests:
        raise ValueError("no drop test given")
    cases = list(cases) if isinstance(cases, (list, tuple)) else [cases] * len(tests)
    problem = experiments(tests, cases, free, bounds, executor, workers)
    try:
        return output_error(problem, max_iterations=max_iterations, progress=progress)
    finally:
        problem.close()


def _started(f: Free, value) -> Free:
    """``f`` starting at ``value`` (kept inside its bounds), or unchanged."""
    if value is None or not np.isfinite(value):
        return f
    value = min(max(float(value), f.low), f.high)
    return Free(f.name, f.targets, f.signal, f.unit, value, f.low, f.high)


def _equation_error_estimate(test, case, frees, executor, workers) -> Estimate:
    names = [f.name for f in frees]
    other = [n for n in names if n not in SUPPORTED]
    if other:
        raise ValueError(f"--method ee estimates {', '.join(SUPPORTED)} only; "
                         f"{other[0]} needs output error (--method oe)")
    result = equation_error(test, case.params, names)
    values = np.array([result.values[n] for n in names])
    std = np.array([result.std.get(n, np.nan) for n in names])
    cov = np.diag(std ** 2)
    for j, a in enumerate(names):
        for k, b in enumerate(names):
            if j != k and (a, b) in result.covariance:
                cov[j, k] = result.covariance[(a, b)]
    frees = [_started(f, result.values[f.name]) for f in frees]
    problem = Problem(case.params, frees, test, case.step, "serial", 1)
    predicted = problem.predict(values)
    residuals = {n: problem.measured[n] - predicted.values[n] for n in problem.signals}
    rho = uncertainty.correlation(cov)
    return Estimate(names=names, units=[f.unit for f in frees], values=values, std=std,
                    crb=std, covariance=cov, correlation=rho,
                    noise_std={n: float(np.sqrt(np.mean(v * v))) for n, v in residuals.items()},
                    residual_rms={n: float(np.sqrt(np.mean(v * v))) for n, v in residuals.items()},
                    iterations=0, converged=True, reason="equation error: one least-squares "
                    "solve", runs=problem.runs, warnings=uncertainty.poorly_separated(names, rho),
                    start=values, predicted=predicted.values)
