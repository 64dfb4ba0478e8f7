"""Wind along the descent as nuisance parameters.

Output error has no process noise: a turbulent wind the model does not know biases
the aerodynamic estimates. Much of a turbulent wind's power lies at periods longer
than a drop (Dryden's horizontal scale of 533 m at a 10 m/s descent is a 51 s
correlation time), where it acts as a slowly changing wind. :func:`wind_nuisance`
gives the model a wind profile of K rows in altitude spanning the canopy's path
(linear between rows, ``windfield.profile``; for a descending canopy altitude maps to
time, so K rows are a piecewise-linear wind history) and names its cells as free
parameters, to be estimated with the aerodynamics.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model.parameters import table_cell_name
from ..model.simulation import Simulator


def wind_nuisance(case, rows: int = 8, components: str = "ne"):
    """A case with a zero wind profile of ``rows`` rows along its canopy's descent, and
    the profile cells to free.

    Parameters
    ----------
    case : parafmu.model.cases.Case
        Without a wind profile of its own.
    rows : int
        Rows of the profile (at most the FMU's 8).
    components : str
        Which of ``n``, ``e``, ``d`` to free.

    Returns
    -------
    (Case, list of str)
        The case with the profile, and the free names ``windfield.profile[k].c``.

    Raises
    ------
    ValueError
        The case has a profile already, or ``rows`` is not 2..8.
    """
    if case.params.windfield.profile:
        raise ValueError("the case has a wind profile of its own: free its cells by name")
    if not 2 <= rows <= 8:
        raise ValueError(f"rows = {rows}: accepted 2 .. 8 (the FMU's profile capacity)")
    run = Simulator(case.params).run(case.stop_time, case.step)
    heights = [-run[f"chute[{i}].r_d"] for i in range(1, case.params.n_chutes + 1)]
    low, high = min(h.min() for h in heights), max(h.max() for h in heights)
    altitudes = np.linspace(low, high, rows)
    profile = tuple((float(h), 0.0, 0.0, 0.0) for h in altitudes)
    windfield = dataclasses.replace(case.params.windfield, profile=profile)
    params = dataclasses.replace(case.params, windfield=windfield)
    names = [table_cell_name("windfield.profile", k, c) for k in range(1, rows + 1)
             for c in components]
    return dataclasses.replace(case, params=params), names
