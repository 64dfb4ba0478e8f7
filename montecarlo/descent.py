"""One dispersed descent on the direct model, reduced to its summary metrics.

The whole trajectory is one compiled call (:meth:`parafmu.model.simulation.Simulator.run`).
When the capsule reaches the ground (``ground.altitude``) the run raises with the
history to the last communication point before; from there the touchdown is found as
``parafmu run`` finds it through the FMU (:func:`parafmu.app.runner._last_good_time`):
the step the model refused is halved and taken as far as it is accepted, to
:data:`TOUCHDOWN_RESOLUTION`, which leaves the capsule within |v|·2e-9 s of the
ground. The metrics (SI):

* ``touchdown_time`` [s], ``touchdown_speed`` [m/s] (the capsule's descent rate,
  ``capsule.v_d``, there) and ``touchdown_horizontal_speed`` [m/s];
* ``landing_n``, ``landing_e`` [m]: the capsule's position there;
* ``peak_tension[i]`` [N]: riser i's ``chute[i].peak_tension`` at the end (the peak over
  every integration substep); for a reefed study ``peak_tension[i].stage<k>`` and
  ``peak_tension[i].full``: the largest ``chute[i].tension`` at the communication points
  in reefed stage k and after the last disreef (NaN if never reached);
* ``max_swing`` [rad]: the largest ``swing`` (the cluster's mean riser from the
  vertical); ``max_flyout`` [rad]: the largest ``chute[i].flyout`` of any canopy.

A run that does not reach the ground by the stop time, or leaves the domain otherwise
(a non-finite state), is a failed row: its ``status`` says why, its touchdown metrics
are NaN and the others are those of the history it has.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.integrator import GROUND
from ..model.simulation import DomainError, Simulator

#: The touchdown time is found to this [s] (as ``parafmu run`` does through the FMU).
TOUCHDOWN_RESOLUTION = 1e-9
#: A refused step ends on the ground when the capsule is this close above it [m].
TOUCHDOWN_HEIGHT = 1e-3
#: The run's ``status`` when it landed.
OK = "ok"


def metric_names(n_chutes: int, stages: int) -> list[str]:
    """The metric columns of a study with N canopies and at most ``stages`` reefed
    stages (0: unreefed), in table order."""
    names = ["touchdown_time", "touchdown_speed", "touchdown_horizontal_speed",
             "landing_n", "landing_e"]
    for i in range(1, n_chutes + 1):
        names.append(f"peak_tension[{i}]")
        if stages:
            names += [f"peak_tension[{i}].stage{k}" for k in range(1, stages + 1)]
            names.append(f"peak_tension[{i}].full")
    return names + ["max_swing", "max_flyout"]


def metric_unit(name: str) -> str:
    """The SI unit of a metric column."""
    if name.startswith("peak_tension"):
        return "N"
    if name.startswith("max_"):
        return "rad"
    return {"touchdown_time": "s", "landing_n": "m", "landing_e": "m"}.get(name, "m/s")


def _touchdown(sim: Simulator, step: float) -> float:
    """From the step ``sim`` refused at the ground: step on by halves of it as far as
    the model accepts, to :data:`TOUCHDOWN_RESOLUTION`; the time reached."""
    span = step
    while span > TOUCHDOWN_RESOLUTION:
        span *= 0.5
        try:
            sim.step(span)
        except DomainError as exc:
            if exc.status != GROUND:
                raise
    return sim.time


def descend(params, stop_time: float, step: float, stages: int = 0) -> tuple[str, dict]:
    """Run one descent to the ground: its status and metrics.

    Parameters
    ----------
    params : parafmu.model.parameters.Parameters
    stop_time : float
        The latest time [s] the ground may be reached.
    step : float
        Communication step [s] (the history's sampling).
    stages : int
        The study's most reefed stages (the per-stage peak columns).

    Returns
    -------
    (str, dict)
        ``"ok"`` or why the run failed, and the metrics by :func:`metric_names`.
    """
    n = params.n_chutes
    metrics = dict.fromkeys(metric_names(n, stages), math.nan)
    sim = Simulator(params)
    status = None
    try:
        history = sim.run(stop_time, step)
        status = f"ground not reached by t = {stop_time:g} s (h = {sim.y[0]:.6g} m)"
        end = None
    except DomainError as exc:
        history = exc.partial
        if exc.status != GROUND:
            status = f"left the domain: {exc}"
            end = None
        else:
            try:
                _touchdown(sim, step)
            except DomainError as inner:
                status, end = f"left the domain near the ground: {inner}", None
            else:
                end = dict(zip(sim.names, sim.y.tolist()))
                above = end["h"] - params.ground.altitude
                if above > TOUCHDOWN_HEIGHT:
                    status = (f"refused a step {above:.6g} m above the ground at "
                              f"t = {sim.time:.6g} s (not a touchdown)")
                    end = None
    _history_metrics(metrics, history, sim, n, stages)
    if end is not None:
        metrics["touchdown_time"] = sim.time
        metrics["touchdown_speed"] = end["capsule.v_d"]
        metrics["touchdown_horizontal_speed"] = math.hypot(end["capsule.v_n"],
                                                           end["capsule.v_e"])
        metrics["landing_n"], metrics["landing_e"] = end["capsule.r_n"], end["capsule.r_e"]
        metrics["max_swing"] = max(metrics["max_swing"], end["swing"])
        metrics["max_flyout"] = max([metrics["max_flyout"]] + [
            end[f"chute[{i}].flyout"] for i in range(1, n + 1)])
        status = OK
    return status, metrics


def _history_metrics(metrics: dict, history, sim: Simulator, n: int, stages: int) -> None:
    """The peaks over the history's rows (and the integrator's running peak tension)."""
    if history is None or len(history) == 0:
        return
    metrics["max_swing"] = float(np.max(history["swing"]))
    metrics["max_flyout"] = float(max(np.max(history[f"chute[{i}].flyout"])
                                      for i in range(1, n + 1)))
    peaks = sim.peak_tension   # the running peak, through the touchdown search too
    for i in range(1, n + 1):
        metrics[f"peak_tension[{i}]"] = float(peaks[i - 1])
        if stages:
            tension, stage = history[f"chute[{i}].tension"], history[f"chute[{i}].stage"]
            reefs = int(sim.params.chutes[i - 1].reef_stages)   # this run's canopy
            codes = {f"peak_tension[{i}].stage{k}": k for k in range(1, reefs + 1)}
            codes[f"peak_tension[{i}].full"] = reefs + 1
            for name, code in codes.items():
                inside = stage == code
                if np.any(inside):
                    metrics[name] = float(np.max(tension[inside]))
