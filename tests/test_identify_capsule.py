"""Identification of a rigid capsule's own parameters (issue 26).

The drop (``identify/examples/drop_rigid_capsule.toml``) is the hanging capsule of
``tests/test_rigid_capsule.py``: a 2000 kg capsule of pitch inertia 3000 kg m2 under a
100 kg canopy on a rigid 20 m riser attached 1.5 m above its CG, with the geometric
aerodynamics at a fixed q that carries the weight, released so that it swings and
rocks. Its truth is run through the built FMU and sampled by the attitude, gyro and GPS
sensors of ``identify/examples/noise_rigid_capsule.toml``; the model identified is the
direct one. The references: the capsule's linearised Lagrangian modes
(``tests/capsule_references.py``), which know nothing of parafmu, and the truth the
drop was made with.
"""

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import capsule_references as ref
from parafmu.app.cli import main
from parafmu.identify import DataError, identify, read_noise, read_test, write_test
from parafmu.identify.free import resolve
from parafmu.identify.noise import Sensor
from parafmu.identify.response import Problem
from parafmu.identify.synthetic import add_noise, simulate_test, truth_run
from parafmu.model import load_case
from parafmu.model.parameters import Parameters
from parafmu.model.simulation import Simulator

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"
CASE = EXAMPLES / "drop_rigid_capsule.toml"
NOISE = EXAMPLES / "noise_rigid_capsule.toml"
G0 = 9.80665
#: The drop's physics, as the case file states it (SI).
DROP = dict(m0=2000.0, m1=100.0, L=20.0, l=1.5, S=200.0, CA=0.8, CN_alpha=0.6, g=G0,
            CN_alphadot=0.1, ref_length=16.0, rho=1.0)
DROP["q_bar"] = (DROP["m0"] + DROP["m1"]) * G0 / (DROP["S"] * DROP["CA"])
TRUE_IYY = 3000.0
FREE = ["capsule.inertia_yy", "chute.CN_alpha", "chute.CN_alphadot"]
TRUTH = np.array([TRUE_IYY, 0.6, 0.1])
#: Where the identification starts: a third too much inertia, the canopy's
#: coefficients off by 17 % and 100 %.
START = {"capsule.inertia_yy": 4000.0, "chute[1].CN_alpha": 0.5, "chute[1].CN_alphadot": 0.2}


@pytest.fixture(scope="module")
def drop(fmu_factory):
    case = load_case(CASE)
    return case, read_noise(NOISE, 1), truth_run(case, fmu_factory(1))


def _started(case):
    return dataclasses.replace(case, params=case.params.with_values(START))


def _two_mode_misfit(t, theta, I_yy):
    """RMS misfit, relative to theta's RMS, of theta(t) by the best sum of the
    reference's two oscillatory modes at I_yy (and a constant)."""
    modes = ref.hanging_capsule_modes(I_yy=I_yy, **DROP)["oscillatory"]
    columns = [np.ones_like(t)]
    for value in modes:
        e = np.exp(value * t)
        columns += [e.real, e.imag]
    basis = np.column_stack(columns)
    fit = basis @ np.linalg.lstsq(basis, theta, rcond=None)[0]
    return np.sqrt(np.mean((theta - fit) ** 2) / np.mean(theta ** 2))


def test_the_drop_rocks_in_the_reference_modes_of_its_inertia(drop):
    """The capsule's pitch history is the sum of the Lagrangian's two modes (periods
    2.48 and 1.84 s) at the true inertia, to the swing's nonlinearity (measured 2.3 %
    misfit at a 19 deg amplitude); the modes of 10 % more inertia miss it (29 %)."""
    case, _, run = drop
    t, theta = np.asarray(run["time"]), np.asarray(run["capsule.theta"])
    assert np.degrees(np.abs(theta).max()) == pytest.approx(19.1, abs=0.2)
    assert _two_mode_misfit(t, theta, TRUE_IYY) < 0.04
    assert _two_mode_misfit(t, theta, 1.1 * TRUE_IYY) > 0.2


def test_output_error_recovers_the_pitch_inertia_within_3_sigma(drop):
    """From 4000 kg m2 to the truth: measured 3000.4 +- 0.47 kg m2 (0.016 %), the
    canopy's C_N_alpha 0.04 % and C_N_alphadot 0.14 %."""
    case, sensors, run = drop
    test = add_noise(run, sensors, case.step, np.random.default_rng(1))
    est = identify(test, _started(case), FREE, start="case")
    assert est.converged and est.iterations <= 12
    assert est.names == FREE and est.units == ["kg.m2", "1/rad", "1"]
    assert np.all(np.abs(est.values - TRUTH) < 3 * est.std), (est.values, est.std)
    relative = est.std / TRUTH
    assert relative[0] < 1e-3 and relative[1] < 1e-3 and relative[2] < 5e-3, relative
    assert relative[0] > 1e-5                   # a bound of the noise, not of round-off
    assert not est.warnings
    for sensor in sensors:                      # the sensors' noise, in SI
        assert est.noise_std[sensor.signal] == pytest.approx(sensor.sigma, rel=0.1)


def test_identify_cli_frees_the_capsule_inertia(drop, tmp_path, capsys):
    case, sensors, run = drop
    csv = write_test(add_noise(run, sensors, case.step, np.random.default_rng(2)),
                     tmp_path / "drop.csv")
    assert "capsule.theta [rad]" in csv.read_text().splitlines()[0]
    assert main(["identify", str(csv), "--case", str(CASE), "--free", ",".join(FREE),
                 "--start", "case", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["estimates"]["capsule.inertia_yy"]
    assert out["unit"] == "kg.m2"
    assert abs(out["value"] - TRUE_IYY) < 3 * out["std"] < 3e-3 * TRUE_IYY


def test_attitude_sensors_and_columns_read_in_their_units(tmp_path):
    sensors = {s.signal: s for s in read_noise(NOISE, 1)}
    assert sensors["capsule.theta"].sigma == pytest.approx(math.radians(0.5), rel=1e-12)
    assert sensors["capsule.q"].sigma == pytest.approx(math.radians(0.5), rel=1e-12)
    path = tmp_path / "attitude.csv"
    path.write_text("time [s],capsule.theta [deg],capsule.q [deg/s],capsule.tilt [deg],"
                    "capsule.psi [deg]\n0,10,-20,10,180\n0.1,,30,,-90\n")
    test = read_test(path, 1)
    assert test.signals["capsule.theta"][0] == pytest.approx(math.radians(10.0), rel=1e-12)
    assert test.signals["capsule.q"] == pytest.approx(np.radians([-20.0, 30.0]), rel=1e-12)
    assert test.signals["capsule.psi"][1] == pytest.approx(-math.pi / 2, rel=1e-12)
    assert np.isnan(test.signals["capsule.tilt"][1])


def test_a_yaw_through_pi_is_compared_modulo_2_pi(drop):
    """A capsule spinning at 1 rad/s about its axis yaws through +-pi every 6 s: with
    the yaw measured (noise 0.5 deg), the residuals are the noise, not jumps of 2 pi,
    and the inertia is recovered with it. (Started 10 % off: from a third too much
    inertia this drop's cost has a local minimum at 3517 kg m2, a barrier in the yaw's
    phase between it and the truth.)"""
    case, sensors, _ = drop
    spinning = dataclasses.replace(case, params=case.params.with_values({"init.r": 1.0}))
    run = Simulator(spinning.params).run(case.stop_time, case.step)
    psi = np.asarray(run["capsule.psi"])
    assert np.sum(np.abs(np.diff(psi)) > math.pi) >= 4          # it wraps
    yaw = Sensor("capsule.psi", math.radians(0.5), 10.0)
    test = add_noise(run, sensors + [yaw], case.step, np.random.default_rng(3))
    problem = Problem(spinning.params, resolve(spinning.params, FREE), test, case.step)
    predicted = problem.predict(problem.start)
    residual = problem.measured["capsule.psi"] - predicted.values["capsule.psi"]
    assert np.sqrt(np.mean(residual ** 2)) == pytest.approx(yaw.sigma, rel=0.1)
    near = spinning.params.with_values({"capsule.inertia_yy": 3300.0,
                                        "chute[1].CN_alpha": 0.55, "chute[1].CN_alphadot": 0.12})
    est = identify(test, dataclasses.replace(spinning, params=near), FREE, start="case")
    assert est.converged
    assert np.all(np.abs(est.values - TRUTH) < 3 * est.std), (est.values, est.std)
    assert est.noise_std["capsule.psi"] == pytest.approx(yaw.sigma, rel=0.1)


#: The capsule's own aerodynamics (a 4 m heat shield): (alpha_T, C_A, C_N, C_m) rows.
CAPSULE_AERO = dict(aero_table=((0.0, 1.3, 0.0, 0.0), (0.35, 1.25, 0.1, -0.06),
                                (0.7, 1.1, 0.2, -0.12), (1.2, 0.8, 0.3, -0.15)),
                    aero_ref_area=12.6, aero_ref_length=4.0, aero_Cmq=-0.3)


def test_the_capsules_pitch_damping_is_recovered_with_its_inertia(drop, fmu_factory):
    """The drop with the physical (wind-angle) aerodynamics and the capsule's own, at
    its terminal 15.3 m/s: the capsule's C_mq (-0.3) and inertia from 10 % and 100 %
    off (measured: C_mq -0.3042 +- 0.0022, 0.73 %; I_yy 0.053 %, correlated -0.957
    with C_N_alphadot, which the wind-angle swing leaves at 11 %: the warning)."""
    case, sensors, _ = drop
    params = dataclasses.replace(
        case.params, capsule=dataclasses.replace(case.params.capsule, **CAPSULE_AERO),
        aero=dataclasses.replace(case.params.aero, angle=0, q_fixed=0.0))
    truth = dataclasses.replace(case, params=params.with_values({"init.v_d": 15.3}))
    run = truth_run(truth, fmu_factory(1))
    assert run["capsule.v_d"][-1] == pytest.approx(15.3, abs=0.05)      # terminal
    assert np.degrees(run["capsule.alpha_total"].max()) > 10.0            # it rocks
    test = add_noise(run, sensors, case.step, np.random.default_rng(0))
    free = ["capsule.inertia_yy", "capsule.aero_Cmq", "chute.CN_alpha", "chute.CN_alphadot"]
    start = truth.params.with_values({"capsule.inertia_yy": 3300.0, "capsule.aero_Cmq": 0.0,
                                      "chute[1].CN_alpha": 0.5, "chute[1].CN_alphadot": 0.2})
    est = identify(test, dataclasses.replace(truth, params=start), free, start="case")
    assert est.converged
    expected = np.array([TRUE_IYY, -0.3, 0.6, 0.1])
    assert np.all(np.abs(est.values - expected) < 3 * est.std), (est.values, est.std)
    assert est.std[0] < 1e-3 * TRUE_IYY and est.std[1] < 0.01 * 0.3


# ---------------------------------------------------------------------------------
# What can be freed and measured, and the errors
# ---------------------------------------------------------------------------------

def test_capsule_parameters_are_freed_by_their_fmu_names_with_units_and_bounds():
    params = load_case(CASE).params
    inertia, product, point = resolve(params, ["capsule.inertia_yy", "capsule.inertia_xz",
                                               "capsule.attach[1].z"])
    assert (inertia.unit, inertia.start, inertia.low, inertia.high) == (
        "kg.m2", 3000.0, 1e-6, 1e9)
    assert (product.unit, product.start, product.low) == ("kg.m2", 0.0, -1e9)
    assert (point.targets, point.unit, point.start, point.low, point.high) == (
        ("capsule.attach[1].z",), "m", -1.5, -100.0, 100.0)
    aero = params.with_values({"capsule.aero_ref_area": 10.0, "capsule.aero_ref_length": 3.0})
    aero = dataclasses.replace(aero, capsule=dataclasses.replace(
        aero.capsule, aero_table=((0.0, 1.2, 0.0, 0.0), (0.5, 1.1, 0.3, -0.1))))
    cm, cmq, area = resolve(aero, ["capsule.aero_table[2].Cm", "capsule.aero_Cmq",
                                   "capsule.aero_ref_area"])
    assert (cm.unit, cm.start, cm.low, cm.high) == ("1", -0.1, -10.0, 10.0)
    assert (cmq.unit, cmq.start) == ("1/rad", 0.0)
    assert area.unit == "m2" and 0.0 < area.low < 1e-6      # the model refuses S = 0


@pytest.mark.parametrize("name, what", [
    ("capsule.inertia_yy", "inertia"), ("capsule.inertia_xz", "inertia"),
    ("capsule.attach[1].z", "attach points"), ("capsule.aero_Cmq", "aerodynamics"),
    ("capsule.aero_table[1].CA", "aerodynamics")])
def test_a_point_capsule_refuses_the_rigid_capsules_parameters(name, what):
    with pytest.raises(ValueError, match=rf"free parameter {re.escape(name)}: a rigid "
                                         rf"capsule's {what}: capsule.model must be 1 "
                                         r"\(rigid\), and the case's capsule is a point "
                                         r"mass \(capsule.model = 0\)"):
        resolve(Parameters(), [name])


def test_an_attach_row_no_riser_uses_and_absent_aerodynamics_are_refused():
    params = load_case(CASE).params
    two = dataclasses.replace(params, capsule=dataclasses.replace(
        params.capsule, attach=((0.0, 0.0, -1.5), (0.5, 0.0, -1.0))))
    with pytest.raises(ValueError, match=r"capsule.attach\[2\].x: no riser or harness leg "
                                         r"ends at capsule.attach\[2\].*rows in use: 1"):
        resolve(two, ["capsule.attach[2].x"])
    with pytest.raises(ValueError, match=r"capsule.attach\[3\].x: the case's "
                                         r"capsule.attach has 2 rows"):
        resolve(two, ["capsule.attach[3].x"])
    for name in ("capsule.aero_Cmq", "capsule.aero_ref_area", "capsule.aero_table[1].Cm"):
        with pytest.raises(ValueError, match=rf"{re.escape(name)}: no effect: the case's "
                                             r"capsule has no aerodynamics"):
            resolve(params, [name])


def test_a_point_capsules_attitude_is_no_measurement(drop):
    case, sensors, run = drop
    test = add_noise(run, sensors, case.step, np.random.default_rng(5))
    point = dataclasses.replace(case, params=Parameters(chutes=(
        dataclasses.replace(case.params.chutes[0], attach=0),)))
    with pytest.raises(DataError, match=r"column capsule.theta: a rigid capsule's output, "
                                        r"zero on this model: capsule.model must be 1"):
        identify(test, point, ["chute.CN_alpha"], start="case")
    with pytest.raises(ValueError, match=r"sensor capsule.theta: a rigid capsule's output"):
        simulate_test(point, sensors, 1)        # refused before any FMU is built
    unused = Sensor("capsule.attach[2].force_x", 50.0, 50.0)
    loads = add_noise(run, [unused], case.step, np.random.default_rng(6))
    with pytest.raises(DataError, match=r"column capsule.attach\[2\].force_x: zero on "
                                        r"this model: no riser or harness leg ends at "
                                        r"capsule.attach\[2\]"):
        identify(loads, case, ["capsule.inertia_yy"], start="case")
    used = Sensor("capsule.attach[1].force_x", 50.0, 50.0)     # the riser's load cell
    cell = add_noise(run, [used], case.step, np.random.default_rng(7))
    problem = Problem(case.params, resolve(case.params, FREE), cell, case.step)
    assert problem.signals == ["capsule.attach[1].force_x"]


@pytest.mark.slow
def test_over_20_seeds_the_inertias_bound_is_honest(drop):
    """The estimates' spread over 20 noise seeds is 0.5 to 2 times the mean corrected
    bound, and their mean within 3 standard errors (bound / sqrt 20) of the truth
    (measured: spread 1.21, 1.05 and 0.86 times the bounds of 0.015 %, 0.038 % and
    0.13 %; mean errors -0.33, +0.30 and +1.4 standard errors; 8 iterations each)."""
    case, sensors, run = drop
    values, bounds = [], []
    for seed in range(20):
        test = add_noise(run, sensors, case.step, np.random.default_rng(100 + seed))
        est = identify(test, _started(case), FREE, start="case")
        assert est.converged
        values.append(est.values)
        bounds.append(est.std)
    values, bounds = np.array(values), np.array(bounds)
    ratio = values.std(axis=0, ddof=1) / bounds.mean(axis=0)
    assert np.all((0.5 < ratio) & (ratio < 2.0)), ratio
    standard_error = bounds.mean(axis=0) / np.sqrt(len(values))
    assert np.all(np.abs(values.mean(axis=0) - TRUTH) < 3 * standard_error), values.mean(0)
