"""The capsule–parachute model: parameters, case files, the right-hand side and the
simulator (the numerical core of the FMU).

Public names (imported on first use: the FMU loads this package without the case
loader's dependencies): :func:`load_case`, :class:`Parameters`, :class:`Simulator`,
:func:`f` (``ẋ = f(t, x, u, params)``).
"""

_EXPORTS = {"load_case": ".cases", "Case": ".cases", "CaseError": ".cases",
            "Parameters": ".parameters", "ParameterError": ".parameters",
            "Simulator": ".simulation", "f": ".dynamics"}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
