"""Trim, linearisation, modes, sweeps and stability margins of the model.

>>> from parafmu.model import load_case
>>> from parafmu.linearize import trim, linearize, modes
>>> point = trim(load_case("cases/case06b_pendulum_damped.toml").params)  # doctest: +SKIP
>>> [m.name for m in modes(point)]                                       # doctest: +SKIP
"""

from .margins import Margins, margins
from .modes import Mode, linearize, modes
from .sweep import sweep
from .trim import Trim, TrimError, trim

__all__ = ["trim", "linearize", "modes", "sweep", "margins", "Trim", "TrimError", "Mode",
           "Margins"]
