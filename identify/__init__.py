"""System identification on the capsule–parachute model: drop-test data, synthetic
tests, equation-error start values, output-error maximum likelihood with Cramér–Rao
bounds corrected for coloured residuals, and experiment design.

>>> from parafmu.model import load_case
>>> from parafmu.identify import read_noise, simulate_test, identify
>>> case = load_case("cases/case06b_pendulum_damped.toml")            # doctest: +SKIP
>>> test = simulate_test(case, read_noise("noise.toml"), seed=1)       # doctest: +SKIP
>>> est = identify(test, case, ["chute.CN_alpha", "chute.CN_alphadot"])  # doctest: +SKIP
"""

_EXPORTS = {"read_test": ".data", "write_test": ".data", "TestData": ".data",
            "DataError": ".data", "read_noise": ".noise", "NoiseError": ".noise",
            "Sensor": ".noise", "simulate_test": ".synthetic", "identify": ".api",
            "identify_tests": ".api",
            "equation_error": ".least_squares", "dryden_wind": ".dryden",
            "compare_designs": ".design", "Estimate": ".output_error",
            "wind_nuisance": ".nuisance"}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
