"""Cases 1–5 (Appendices A–E) through the built FMU, against independent references."""

import dataclasses
import math

import numpy as np
import pytest

from parafmu.app.figures import figure, relative_errors
from parafmu.app.runner import run_case_fmu
from parafmu.model import references
from parafmu.model.simulation import Simulator
from parafmu.model.units import convert

from conftest import case

DESCENT = ["case01", "case02", "case03", "case04", "case05"]


@pytest.fixture(scope="module")
def runs(fmu):
    """Each case run once through the FMU: (case, result)."""
    return {name: (case(name), run_case_fmu(case(name), fmu)) for name in DESCENT}


@pytest.mark.parametrize("name", DESCENT)
def test_histories_match_reference(runs, name):
    c, result = runs[name]
    assert result["time"][-1] == pytest.approx(c.stop_time)
    reference = references.histories(c, result["time"])
    errors = relative_errors(result, reference, c.reference["compare"])
    assert set(errors) == set(c.reference["compare"]) and len(errors) >= 3
    for output, err in errors.items():
        assert err <= 1e-4, f"{name} {output}: relative error {err:.2e}"


# (case, figure, stated value, stated unit, tolerance in that unit)
STATED = [
    ("case01", "q_start", 1.198, "psf", 5e-4),
    ("case01", "v_down_start", 34.19, "ft/s", 5e-3),
    ("case02", "q_start", 1.198, "psf", 5e-4),
    ("case03", "decel_start", 22.0, "ft/s**2", 0.5),
    ("case03", "v_air_start", 44.2, "ft/s", 0.05),
    ("case03", "v_air_end", 34.2, "ft/s", 0.05),
    ("case03", "v_down_end", 24.19, "ft/s", 5e-3),
    ("case04", "speed_start", 34.19, "ft/s", 5e-3),
    ("case04", "q_start", 1.198, "psf", 5e-4),
    ("case04", "glide_angle", 5.0, "deg", 1e-6),
    ("case04", "lift_to_drag", 0.0875, "1", 5e-5),
    ("case05", "shear_rate", 0.634, "1/s", 5e-4),
    ("case05", "v_north_end", 5.0, "ft/s", 1e-3),
]


@pytest.mark.parametrize("name, fig, stated, unit, tol", STATED)
def test_stated_figures(runs, name, fig, stated, unit, tol):
    value, si_unit = figure(fig, runs[name][1], runs[name][0].params)
    assert convert(value, si_unit, unit) == pytest.approx(stated, abs=tol)


def test_case_files_state_the_same_figures():
    """The case files' [expected] tables hold the figures tested above."""
    stated = {(n, f): v for n, f, v, _, _ in STATED}
    for name in DESCENT:
        for e in case(name).expected:
            if (name, e.figure) in stated:
                assert e.value == stated[(name, e.figure)]


@pytest.mark.parametrize("name", ["case03", "case05"])
def test_wind_through_fmu_inputs_gives_the_same_run(runs, fmu, name):
    c, by_field = runs[name]
    by_input = run_case_fmu(c, fmu, wind_as_input=True)
    for output in c.reference["compare"]:
        np.testing.assert_allclose(by_input[output], by_field[output], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("name", DESCENT)
def test_direct_model_and_fmu_agree_to_round_off(runs, name):
    c, result = runs[name]
    direct = Simulator(c.params).run(c.stop_time, c.step)
    for output in c.reference["compare"]:
        scale = np.max(np.abs(direct[output]))
        assert np.max(np.abs(direct[output] - result[output])) <= 1e-12 * scale


def _variant(c, riser_model=None, stop_time=None, **riser_fields):
    params = c.params
    if riser_model is not None:
        params = dataclasses.replace(params, riser=dataclasses.replace(params.riser,
                                                                         model=riser_model))
    return dataclasses.replace(c, params=params, stop_time=stop_time or c.stop_time)


@pytest.mark.parametrize("name, riser_model, stop_time", [
    ("case01", 1, None),    # elastic risers: the equilibrium start has no transient
    ("case04", 1, 60.0),    # the glide holds until the coning mode grows (see case04)
    ("case04", 0, 60.0),
])
def test_other_riser_models_hold_the_fixed_system_solution(fmu, name, riser_model, stop_time):
    c = _variant(case(name), riser_model, stop_time)
    result = run_case_fmu(c, fmu)
    reference = references.histories(c, result["time"])
    for output, err in relative_errors(result, reference, c.reference["compare"]).items():
        assert err <= 1e-4, f"{name} riser {riser_model} {output}: {err:.2e}"


def test_glide_with_rigid_risers_departs_later_by_coning(fmu):
    """The out-of-plane instability noted in case 4 is real and slow: visible by 140 s."""
    c = _variant(case("case04"), 0, 140.0)
    result = run_case_fmu(c, fmu, output=["chute[1].flyout"])
    flyout = result["chute[1].flyout"]
    assert np.max(flyout[: len(flyout) * 40 // 140]) < 1e-9
    assert flyout[-1] > 1e-4
