"""Several drop tests identified at once: one parameter vector, each test its own model.

Drops that excite a system differently separate parameters one drop cannot: in a
swing, the canopy's added air mass and C_Nα both set the frequency (ω² ∝ C_Nα /
(m + m_N) for small swings) and are nearly one parameter in a single drop, while the
pendulum's nonlinearity weighs them differently at another amplitude. Output error
over tests k = 1 … K maximises the joint likelihood, each signal of each test with its
own noise variance:

    J(θ) = ½ Σ_k Σ_s N_ks · ln R̂_ks(θ),

so the Fisher information is the sum of the tests' (their noises are independent) and
every formula of :mod:`.output_error` and :mod:`.uncertainty` applies with the signals
named ``k:signal``.

Shared and per-test parameters: the aerodynamic and air-mass parameters
(``chute.CN_alpha``, ``chute.added_volume_normal``, …) are the system's and shared by
all tests; the initial state (``init.*``, ``chute.init_*``, ``chute[i].init_*``), the
air (``windfield.*``, its profile cells ``windfield.profile[k].e``, ``atmosphere.*``)
and the sensor biases (``bias.*``) belong to one flight and get one copy per test,
named ``NAME@k``. Each test has its own case (its initial state, its atmosphere), whose
values start its parameters; a shared parameter starts from the first test's case.
The cases share what C_Nα̇ multiplies (``aero.alphadot``): one shared C_Nα̇ cannot
belong to two definitions.
"""

from __future__ import annotations

import numpy as np

from ..model.choices import AlphaDot
from .free import Free, FreeVectors, resolve
from .response import Predicted, Problem

#: Separates a test's number from a signal's or a per-test parameter's name.
SIGNAL_SEPARATOR, COPY_SEPARATOR = ":", "@"


#: Prefixes of the free parameters that belong to one flight: its initial state, its
#: air (wind, wind profile cells, atmosphere) and its sensors' biases.
FLIGHT_PREFIXES = ("bias.", "init.", "windfield.", "atmosphere.")


def per_test(name: str) -> bool:
    """Whether the free parameter ``name`` belongs to one flight (initial state, air,
    sensor bias) rather than to the system."""
    key = name.partition(".")[2]
    return name.startswith(FLIGHT_PREFIXES) or (name.startswith("chute")
                                                and key.startswith("init_"))


class Experiments(FreeVectors):
    """The drop tests of one identification, as one problem of :func:`.output_error`.

    Parameters
    ----------
    problems : list of Problem
        One per test, each over its own case and its own resolution of the free names.
    names : list of str
        The free parameters as given (shared and per-test alike).
    """

    def __init__(self, problems: list[Problem], names: list[str]):
        self.problems = problems
        self.free: list[Free] = []
        self.columns: list[list[int]] = [[] for _ in problems]
        for name in names:
            if per_test(name):
                for k, problem in enumerate(problems):
                    f = next(f for f in problem.free if f.name == name)
                    self.columns[k].append(len(self.free))
                    self.free.append(Free(f"{name}{COPY_SEPARATOR}{k + 1}", f.targets,
                                          f.signal, f.unit, f.start, f.low, f.high))
                continue
            for k, problem in enumerate(problems):
                self.columns[k].append(len(self.free))
            self.free.append(next(f for f in problems[0].free if f.name == name))
        self.signals = [self.key(k, n) for k, p in enumerate(problems) for n in p.signals]
        self.measured = {self.key(k, n): p.measured[n] for k, p in enumerate(problems)
                         for n in p.signals}
        self.times = {self.key(k, n): p.times[n] for k, p in enumerate(problems)
                      for n in p.signals}

    @staticmethod
    def key(k: int, signal: str) -> str:
        """The joint problem's name of test k's (from 0) signal."""
        return f"{k + 1}{SIGNAL_SEPARATOR}{signal}"

    @property
    def runs(self) -> int:
        return sum(p.runs for p in self.problems)

    def _theta(self, k: int, theta) -> np.ndarray:
        return np.asarray(theta, float)[self.columns[k]]

    def predict(self, theta) -> Predicted:
        """Every test's signals at ``theta`` (one run per test)."""
        out = {}
        for k, problem in enumerate(self.problems):
            values = problem.predict(self._theta(k, theta)).values
            out |= {self.key(k, n): v for n, v in values.items()}
        return Predicted(out)

    def sensitivities(self, theta) -> tuple[Predicted, dict]:
        """The prediction and ∂y/∂θ of every test's signals over all of θ (a test's
        signals do not depend on another test's own parameters)."""
        values, sens = {}, {}
        for k, problem in enumerate(self.problems):
            predicted, local = problem.sensitivities(self._theta(k, theta))
            for n, s in local.items():
                full = np.zeros((s.shape[0], len(self.free)))
                full[:, self.columns[k]] = s
                sens[self.key(k, n)] = full
                values[self.key(k, n)] = predicted.values[n]
        return Predicted(values), sens

    def close(self) -> None:
        for problem in self.problems:
            problem.close()


def experiments(tests, cases, names, bounds=None, executor="serial",
                workers: int = 2) -> Experiments:
    """The joint problem of ``tests``, test k modelled by ``cases[k]``.

    Raises
    ------
    ValueError
        Not one case per test, cases of different ``aero.alphadot``, an unknown free
        parameter, or bounds of a per-test parameter written with its copy's name.
    """
    from .data import check_signals
    if len(cases) != len(tests):
        raise ValueError(f"{len(tests)} tests and {len(cases)} cases: give one case for "
                         "all tests or one per test")
    options = [case.params.aero.alphadot for case in cases]
    if len(set(options)) > 1:
        k = next(k for k, option in enumerate(options) if option != options[0])
        raise ValueError(
            f"the cases of tests 1 and {k + 1} differ in aero.alphadot "
            f"({AlphaDot(options[0]).name.lower()}, {AlphaDot(options[k]).name.lower()}): "
            "the tests share the system's C_N_alphadot, which belongs to one definition")
    names = [n.strip() for n in names if n.strip()]
    problems = []
    for test, case in zip(tests, cases):
        check_signals(test, case.params.n_chutes)
        frees = resolve(case.params, names, test.names, bounds)
        problems.append(Problem(case.params, frees, test, case.step, executor, workers))
    return Experiments(problems, names)


def joined(tests) -> "TestData":
    """The tests as one :class:`.data.TestData` whose signals are named ``k:signal``
    (the joint problem's names), on the union of their sample times: what the report
    draws."""
    from .data import TestData
    time = np.unique(np.concatenate([t.time for t in tests]))
    signals = {}
    for k, test in enumerate(tests):
        rows = np.searchsorted(time, test.time)
        for name, values in test.signals.items():
            column = np.full(len(time), np.nan)
            column[rows] = values
            signals[Experiments.key(k, name)] = column
    return TestData(time, signals, " + ".join(t.source for t in tests))
