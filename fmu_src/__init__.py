"""The FMUs: their slaves, the FMI binary and their building.

Public name: :func:`build_fmu` (the CapsuleParachutes FMU for N parachutes).
"""

_EXPORTS = {"build_fmu": ".build"}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
