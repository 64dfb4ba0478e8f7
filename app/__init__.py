"""The command line and the runs of case files through the FMU.

Public names: :func:`run_case` (a case through the FMU, as a DataFrame), :func:`main`
(the ``parafmu`` command).
"""

_EXPORTS = {"run_case": ".runner", "IncompleteRun": ".runner", "main": ".cli"}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
