"""Monte Carlo dispersions of a case on Dask: dispersion files, the study, its results.

Public names: :func:`load_dispersions` (a dispersion file), :func:`run_study` (the
dispersed runs on a Dask cluster, one row each), :func:`write_study` (``runs.parquet``,
``summary.md`` and the figures into a folder).
"""

_EXPORTS = {"load_dispersions": ".dispersions", "DispersionError": ".dispersions",
            "run_study": ".runner", "write_study": ".output"}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
