"""The model's response at the measurement times, and its output sensitivities.

The direct model (:class:`parafmu.model.simulation.Simulator`, one compiled call per
run) is run from t = 0 to the last sample at the case's communication step; each
signal is read at its own sample times by linear interpolation (exact on the step
grid, where synthetic sensors sample). A bias parameter adds to its signal.

Angles on a circle (:data:`CIRCULAR`: a rigid capsule's roll ``capsule.phi`` and yaw
``capsule.psi`` and a canopy's azimuth, each in (−π, π]) are compared modulo 2π: the
model's history is unwrapped before it is interpolated, and its value at a sample is
taken within π of the measurement, so that a yaw through ±π or a measurement noisy
across it leaves a residual of the noise, not of 2π; their sensitivities are the
differences wrapped likewise.

Output sensitivities are central differences,

    ∂y/∂θ_j ≈ [y(θ + h_j e_j) − y(θ − h_j e_j)] / (2 h_j),   h_j = δ·max(|θ_j|, 1),

δ = 1e-4 (a truncation error of order δ² relative, far below the noise; the fixed-step
RK4 integrator makes y a smooth function of θ, so no adaptive-step noise limits δ); at
a bound the difference is taken one-sided inside it. A bias's sensitivity is 1 on its
signal, without a run. The 2p runs of one Jacobian are independent and are run by a
pool: threads (the compiled kernel releases the GIL), processes, or in turn (the
default: on the shared 2-core machine, loaded by other work, a run of 60 s takes 7 ms
and benchmarks/identify_bench.py measured threads at 0.70 to 1.56 times the serial
wall time over five runs (0.92-0.97 in three back to back) and processes at 1.08 to
1.15: no gain worth a pool by default).
"""

from __future__ import annotations

import concurrent.futures as futures
import dataclasses
import re
from dataclasses import dataclass

import numpy as np

from ..model.parameters import ParameterError, Parameters, table_rows
from ..model.simulation import DomainError, Simulator
from .data import TestData, check_model_signals
from .free import Free, FreeVectors, table_cell

#: Relative step of the central differences.
DELTA = 1e-4
#: Outputs that are angles on a circle, (−π, π] (compared modulo 2π).
CIRCULAR = re.compile(r"^(capsule\.phi|capsule\.psi|chute\[\d+\]\.azimuth)$")
#: The pools a problem may run its simulations in.
EXECUTORS = ("threads", "processes", "serial")


class ModelRunError(RuntimeError):
    """The model could not run with some parameter values (outside its domain)."""


def communication_steps(stop: float, step: float) -> int:
    """The steps of a model run that reaches the last sample at ``stop`` [s]."""
    return int(np.ceil(stop / step - 1e-9))


def run_outputs(params: Parameters, stop: float, step: float, names) -> dict:
    """The model's outputs ``names`` on the communication grid 0, step, … ≥ stop.

    Returns
    -------
    dict
        ``time`` and each name → ndarray.

    Raises
    ------
    ModelRunError
        The run leaves the model's domain (the ground, non-finite states).
    """
    steps = communication_steps(stop, step)
    try:
        table = Simulator(params).run(steps * step, step)
    except DomainError as exc:
        raise ModelRunError(str(exc)) from None
    return {"time": np.array(table["time"])} | {n: np.array(table[n]) for n in names}


def with_cells(params: Parameters, cells: dict) -> Parameters:
    """A copy of ``params`` with table cells (``windfield.profile[3].e`` …) set."""
    tables = {}
    for name, value in cells.items():
        table, row, column = table_cell(name)
        rows = tables.setdefault(table, [list(r) for r in table_rows(params, table)])
        rows[row][column] = value
    for table, rows in tables.items():
        prefix, key = table.split(".")
        group = dataclasses.replace(getattr(params, prefix), **{key: tuple(map(tuple, rows))})
        params = dataclasses.replace(params, **{prefix: group})
    return params


def wrapped(angle):
    """``angle`` [rad] brought into [−π, π)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def at_times(times, run: dict, name: str) -> np.ndarray:
    """Signal ``name`` of a run (``time`` and the outputs on the step grid) at ``times``
    by linear interpolation, an angle on a circle unwrapped first."""
    values = run[name]
    if CIRCULAR.match(name):
        values = np.unwrap(values)
    return np.interp(times, run["time"], values)


@dataclass
class Predicted:
    """The model's signals at the samples: name → values (one per sample)."""

    values: dict


class Problem(FreeVectors):
    """The model, the free parameters and the measurement times of one identification.

    Parameters
    ----------
    params : Parameters
        The model; its values are the start values of the free parameters.
    free : list of Free
    test : TestData
    step : float
        Communication step of the model runs [s].
    executor : {"threads", "processes", "serial"}
        Where the runs of one Jacobian go.
    workers : int
        Pool size.
    """

    def __init__(self, params: Parameters, free: list[Free], test: TestData, step: float,
                 executor: str = "serial", workers: int = 2):
        if executor not in EXECUTORS:
            raise ValueError(f"executor = {executor!r}: accepted {', '.join(EXECUTORS)}")
        check_model_signals(test, params)
        self.params, self.free, self.test, self.step = params, free, test, step
        self.signals = test.names
        self.times = {n: test.samples(n)[0] for n in self.signals}
        self.measured = {n: test.samples(n)[1] for n in self.signals}
        self.stop = max(t[-1] for t in self.times.values())
        self.runs = 0
        self.executor, self.workers = executor, workers
        self._pool = None

    # -- parameter vectors ------------------------------------------------------------

    def parameters(self, theta) -> Parameters:
        """The model with the free (non-bias) parameters set to ``theta``.

        Raises
        ------
        ModelRunError
            A value the model does not accept (its ParameterError's text).
        """
        values = {target: float(v) for f, v in zip(self.free, theta) for target in f.targets}
        cells = {name: values.pop(name) for name in list(values) if table_cell(name)}
        try:
            params = self.params.with_values(values)
            return with_cells(params, cells) if cells else params
        except ParameterError as exc:
            raise ModelRunError(str(exc)) from None

    # -- runs -------------------------------------------------------------------------

    def _sample(self, run: dict, theta) -> Predicted:
        out = {n: at_times(self.times[n], run, n) for n in self.signals}
        for n in self.signals:
            if CIRCULAR.match(n):    # the turn nearest the measurement
                out[n] = self.measured[n] + wrapped(out[n] - self.measured[n])
        for f, v in zip(self.free, theta):
            if f.is_bias:
                out[f.signal] = out[f.signal] + v
        return Predicted(out)

    def _runs(self, parameter_sets: list) -> list:
        """Run the model for each parameter set (in the pool); the sampled runs."""
        self.runs += len(parameter_sets)
        job = (self.stop, self.step, self.signals)
        if self.executor == "serial" or len(parameter_sets) == 1:
            return [run_outputs(p, *job) for p in parameter_sets]
        pool = self._get_pool()
        return list(pool.map(run_outputs, parameter_sets, *([j] * len(parameter_sets)
                                                              for j in job)))

    def _get_pool(self):
        if self._pool is None:
            cls = (futures.ThreadPoolExecutor if self.executor == "threads"
                   else futures.ProcessPoolExecutor)
            self._pool = cls(max_workers=self.workers)
        return self._pool

    def close(self) -> None:
        """Shut the pool down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def predict(self, theta) -> Predicted:
        """The model's signals at ``theta`` (one run).

        Raises
        ------
        ModelRunError
        """
        (run,) = self._runs([self.parameters(theta)])
        return self._sample(run, theta)

    def wind_response(self, theta, wind) -> Predicted:
        """The model's signals at ``theta`` with the wind input history ``wind``
        ((steps, 3), N, E, D [m/s], row k held over step k, as a host feeds the FMU's
        ``wind.*``, the first row also at the start): one run.

        Raises
        ------
        ModelRunError
        """
        self.runs += 1
        try:
            table = Simulator(self.parameters(theta), wind=wind[0]).run_inputs(wind, self.step)
        except DomainError as exc:
            raise ModelRunError(str(exc)) from None
        return self._sample({"time": np.array(table["time"])}
                            | {n: np.array(table[n]) for n in self.signals}, theta)

    def sensitivities(self, theta) -> tuple[Predicted, dict]:
        """The prediction at ``theta`` and the sensitivities ∂y/∂θ, per signal an array
        (samples × parameters): one run plus two per model parameter, in the pool.

        Raises
        ------
        ModelRunError
        """
        theta = np.asarray(theta, float)
        model = [j for j, f in enumerate(self.free) if not f.is_bias]
        points, sets = [], [self.parameters(theta)]
        for j in model:
            h = DELTA * max(abs(theta[j]), 1.0)
            up, down = theta.copy(), theta.copy()
            up[j] = min(theta[j] + h, self.free[j].high)
            down[j] = max(theta[j] - h, self.free[j].low)
            points.append((j, up[j] - down[j]))
            sets += [self.parameters(up), self.parameters(down)]
        runs = self._runs(sets)
        nominal = self._sample(runs[0], theta)
        sens = {n: np.zeros((len(self.times[n]), len(theta))) for n in self.signals}
        for k, (j, width) in enumerate(points):
            up, down = runs[1 + 2 * k], runs[2 + 2 * k]
            for n in self.signals:
                change = at_times(self.times[n], up, n) - at_times(self.times[n], down, n)
                sens[n][:, j] = (wrapped(change) if CIRCULAR.match(n) else change) / width
        for j, f in enumerate(self.free):
            if f.is_bias:
                sens[f.signal][:, j] = 1.0
        return nominal, sens
