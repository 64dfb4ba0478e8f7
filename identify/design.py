"""Experiment design: compare candidate drop tests by the bounds they would give.

For a design — the model with some parameters changed (the excitation: an initial
swing ``chute.init_flyout_rate``, a horizontal gust ``windfield.shear_e`` from
``windfield.shear_time``, a wind shear ``windfield.profile``, the drop's length) and
a set of sensors — the predicted Cramér–Rao bounds are those of white sensor noise of
the sensors' σ at their rates, at the truth (no noise drawn):

    Cov = M⁻¹,   M = Σ_s S_sᵀ S_s / σ_s²,

with S the model's output sensitivities (:mod:`.response`), and the correlations
from Cov. Turbulence or model error would widen them (the coloured-residual
correction); these are the best a design can do, the right measure to rank designs by.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import uncertainty
from .data import TestData
from .free import resolve
from .noise import Sensor, sample_every
from .response import Problem


@dataclass
class Prediction:
    """The predicted bounds of one design.

    Attributes
    ----------
    design : str
    names : list of str
    values : ndarray
        The parameters' values in the design (the truth assumed).
    std : ndarray
        Predicted Cramér–Rao bounds [SI].
    correlation : ndarray
    runs : int
        Model runs taken.
    """

    design: str
    names: list
    values: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    runs: int

    @property
    def relative(self) -> np.ndarray:
        """Bounds relative to the values (inf where a value is 0)."""
        with np.errstate(divide="ignore"):
            return self.std / np.abs(self.values)

    @property
    def worst_correlation(self) -> float:
        """The largest |correlation| between two parameters."""
        p = len(self.names)
        if p < 2:
            return 0.0
        return float(np.max(np.abs(self.correlation[~np.eye(p, dtype=bool)])))


def _sample_times(sensors: list[Sensor], stop: float, step: float) -> TestData:
    """A noise-free placeholder test: each sensor's sample times (values unused)."""
    steps = int(round(stop / step))
    time = np.arange(steps + 1) * step
    signals = {}
    for sensor in sensors:
        values = np.full(len(time), np.nan)
        values[::sample_every(sensor, step)] = 0.0
        signals[sensor.signal] = values
    return TestData(time, signals, "design")


def predicted_bounds(params, free, sensors: list[Sensor], stop: float, step: float,
                     design: str = "design") -> Prediction:
    """The predicted Cramér–Rao bounds of a drop of ``params`` measured by ``sensors``.

    Parameters
    ----------
    params : parafmu.model.Parameters
        The model of the design (the truth).
    free : list of str
        Parameters to be estimated.
    sensors : list of Sensor
        Sensors (σ and rate; biases do not matter here).
    stop : float
        Length of the drop [s].
    step : float
        Communication step [s].
    design : str
        Its name.

    Returns
    -------
    Prediction
    """
    test = _sample_times(sensors, stop, step)
    problem = Problem(params, resolve(params, free, test.names), test, step)
    _, sens = problem.sensitivities(problem.start)
    noise = {s.signal: s.sigma ** 2 for s in sensors}
    cov = np.linalg.pinv(uncertainty.fisher(sens, noise))
    return Prediction(design, [f.name for f in problem.free], problem.start,
                      np.sqrt(np.clip(np.diag(cov), 0.0, None)), uncertainty.correlation(cov),
                      problem.runs)


def compare_designs(case, free, designs: dict, sensors: list[Sensor]) -> list[Prediction]:
    """Predicted bounds of candidate designs, best first (by the largest relative bound).

    Parameters
    ----------
    case : parafmu.model.cases.Case
        The baseline drop (parameters, length, step).
    free : list of str
        The parameters to be estimated.
    designs : dict
        Name → dict of changes: FMU parameter names (``chute[1].init_flyout_rate``),
        shared ``chute.X`` keys (all canopies), ``stop_time`` [s] and ``sensors`` (a
        list of Sensor replacing the baseline's).
    sensors : list of Sensor
        The baseline's sensors.

    Returns
    -------
    list of Prediction
        Sorted by the largest relative bound of each design.
    """
    out = []
    for name, changes in designs.items():
        changes = dict(changes)
        stop = float(changes.pop("stop_time", case.stop_time))
        chosen = changes.pop("sensors", sensors)
        values = {}
        for key, value in changes.items():
            if key.startswith("chute."):
                for i in range(1, case.params.n_chutes + 1):
                    values[f"chute[{i}].{key[6:]}"] = value
            else:
                values[key] = value
        params = case.params.with_values(values)
        out.append(predicted_bounds(params, free, chosen, stop, case.step, name))
    return sorted(out, key=lambda p: float(np.max(p.relative)))
