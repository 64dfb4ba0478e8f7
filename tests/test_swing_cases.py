"""Cases 6–10 (Appendices F–J) through the built FMU, against independent references."""

import dataclasses
import math

import numpy as np
import pytest

from parafmu.app.figures import history, relative_errors
from parafmu.app.runner import run_case_fmu
from parafmu.model import references
from parafmu.model.references import swing

from conftest import case

SWING = ["case06a", "case06b", "case06c", "case07", "case08", "case09", "case10"]

#: Elastic risers this stiff (static stretch ≈ 0.5 mm on 45.72 m) keep every compared
#: history within 1 % of its amplitude; at 1e7 N/m the 4.6 mm stretch lengthens the
#: pendulum enough for case 6a to drift 1.6 % over 60 s.
ELASTIC_STIFFNESS = 1.0e8
ELASTIC_MAX_STEP = 0.001


def elastic(c):
    chutes = c.params.n_chutes
    k = ELASTIC_STIFFNESS
    damping = math.sqrt(k * c.params.chutes[0].mass)   # damping ratio 0.5 of the bounce
    params = c.params.with_values({
        "riser.model": "elastic", "solver.max_step": ELASTIC_MAX_STEP,
        **{f"chute[{i}].riser_stiffness": k for i in range(1, chutes + 1)},
        **{f"chute[{i}].riser_damping": damping for i in range(1, chutes + 1)}})
    return dataclasses.replace(c, params=params)


@pytest.fixture(scope="module")
def runs(fmu):
    return {name: (case(name), run_case_fmu(case(name), fmu)) for name in SWING}


def check(c, result, limit=0.01):
    assert result["time"][-1] == pytest.approx(c.stop_time)
    assert c.stop_time >= 60.0 or c.id == "case06c"
    reference = references.histories(c, result["time"])
    errors = relative_errors(result, reference, c.reference["compare"], "amplitude")
    assert len(errors) >= 4
    for output, err in errors.items():
        assert err <= limit, f"{c.id} {output}: {err:.2e} of the amplitude"
    return errors


@pytest.mark.parametrize("name", SWING)
def test_rigid_risers_match_reference(runs, name):
    check(*runs[name])


@pytest.mark.parametrize("name", SWING)
def test_stiff_elastic_risers_match_reference(fmu, name):
    c = elastic(case(name))
    check(c, run_case_fmu(c, fmu))


def peaks(t, y):
    """Times and values of the local maxima of y (parabolic refinement)."""
    k = np.where((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]))[0] + 1
    a, b, c = y[k - 1], y[k], y[k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    dt = t[1] - t[0]
    return t[k] + shift * dt, b - 0.25 * (a - c) * shift


def test_undamped_pendulum_keeps_its_amplitude_over_20_periods(runs):
    c, result = runs["case06a"]
    t, theta = result["time"], history(result, "swing_e")
    times, heights = peaks(t, theta)
    modes = references.histories(c, t[:2])["_modes"]
    assert len(times) >= 20 and times[19] < t[-1]
    assert np.max(np.abs(heights[:20] / heights[0] - 1.0)) < 0.005
    period = np.mean(np.diff(times[:20]))
    assert period == pytest.approx(2 * math.pi / modes["omega_n"], rel=1e-3)
    assert modes["omega_n"] == pytest.approx(2.65, abs=0.005)


@pytest.mark.parametrize("name, zeta", [("case06b", 0.80), ("case06c", -0.42)])
def test_damped_and_divergent_pendulum_rates(runs, name, zeta):
    c, result = runs[name]
    t, theta = result["time"], history(result, "swing_e")
    modes = references.histories(c, t[:2])["_modes"]
    assert modes["zeta"] == pytest.approx(zeta, abs=0.005)
    omega, z = modes["omega_n"], modes["zeta"]
    omega_d = omega * math.sqrt(1 - z * z)
    # the envelope: theta = A e^(-z w t) sin(w_d t); fit its exponent to the swing
    # (the signed swing over a known sine cancels the oscillation)
    s = np.sin(omega_d * t)
    use = (np.abs(s) > 0.5) & (np.abs(theta) > 1e-7)   # above round-off: the first seconds
    assert use.sum() > 100
    rate = np.polyfit(t[use], np.log(np.abs(theta[use] / s[use])), 1)[0]
    assert rate == pytest.approx(-z * omega, rel=0.01)


def test_flyout_oscillates_about_its_equilibrium(runs):
    c, result = runs["case07"]
    p = c.params
    chute = p.chutes[0]
    eq = swing.flyout_equilibrium(mass_load=p.capsule.mass, mass_canopy=chute.mass,
                                  riser_length=chute.riser_length, q_inf=p.aero.q_fixed,
                                  area=chute.area, CA=chute.CA, CN_alpha=chute.CN_alpha,
                                  alpha_trim=chute.alpha_trim)
    assert math.degrees(eq["phi_eq"]) == pytest.approx(14.98, abs=0.005)
    assert eq["omega_n"] == pytest.approx(1.3163, abs=5e-4)
    t, phi = result["time"], result["chute[1].flyout"]
    times, heights = peaks(t, phi)
    # small oscillation from 13.33 deg: symmetric about phi_eq at omega_n (1 % bar)
    assert 2 * math.pi / np.mean(np.diff(times)) == pytest.approx(eq["omega_n"], rel=0.01)
    assert 0.5 * (heights.mean() + phi.min()) == pytest.approx(eq["phi_eq"], rel=0.01)


def test_maypole_required_normal_force(runs):
    c, result = runs["case08"]
    orbit = references.histories(c, result["time"][:2])["_orbit"]
    assert orbit["CN_required"] == pytest.approx(0.0069, abs=5e-5)
    assert orbit["q_inf"] / 47.88025898 == pytest.approx(1.2406, abs=5e-5)
    # the azimuth turns at 5 deg/s for both canopies
    for i in (1, 2):
        rate = np.polyfit(result["time"], history(result, f"chute[{i}].azimuth_unwrapped"), 1)[0]
        assert math.degrees(rate) == pytest.approx(5.0, rel=1e-6)


def test_proximity_outputs_of_the_nonplanar_flyout(runs):
    c, result = runs["case10"]
    distance = result["chute[1].prox_distance"]
    expected = 2 * c.params.chutes[0].riser_length * np.sin(result["chute[1].flyout"])
    np.testing.assert_allclose(distance, expected, rtol=1e-9)
    assert np.all(np.abs(result["chute[1].prox_angle"]) > 0.1)


def light_canopy_pendulum(mass_ratio):
    """Wind-angle aerodynamics acting as pure drag (C_N_alpha = C_A) on light canopies
    over a heavy capsule, rigid 150 ft risers, terminal descent with a small swing."""
    from parafmu.model.parameters import G0, Parameters
    from parafmu.model.simulation import Simulator
    base = Parameters()
    canopy = mass_ratio * base.capsule.mass / 2
    weight = (base.capsule.mass + 2 * canopy) * G0
    area, ca = 2 * base.chutes[0].area, 0.85
    speed = math.sqrt(2 * weight / (base.atmosphere.rho0 * area * ca))
    chute = dict(mass=canopy, CA=ca, CN_alpha=ca, CN_alphadot=0.0, riser_length=45.72,
                 init_azimuth=math.pi / 2, init_flyout_rate=0.01)
    p = base.with_values({"riser.model": "rigid", "aero.angle": "wind", "solver.max_step": 5e-4,
                          "init.v_d": speed, "init.h": 3000.0,
                          **{f"chute[{i}].{k}": v for i in (1, 2) for k, v in chute.items()}})
    r = Simulator(p).run(60.0, 0.01)
    times, heights = peaks(r["time"], history(r, "swing_e"))
    delta = math.log(heights[0] / heights[1])
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    omega = 2 * math.pi / ((times[1] - times[0]) * math.sqrt(1 - zeta**2))
    return omega, zeta, speed


def test_light_canopy_wind_pendulum_tends_to_the_simple_pendulum():
    """The light-canopy limit: omega_n -> sqrt(g/L), zeta -> V/(2 sqrt(g L)) as the canopy mass -> 0.
    Stated tolerance: 0.2 % at canopy/capsule mass 1e-3, closer than at 1e-2."""
    g, length = 9.80665, 45.72
    errors = []
    for ratio in (1e-2, 1e-3):
        omega, zeta, speed = light_canopy_pendulum(ratio)
        errors.append((abs(omega / math.sqrt(g / length) - 1),
                       abs(zeta / (speed / (2 * math.sqrt(g * length))) - 1)))
    (w2, z2), (w3, z3) = errors
    assert w3 < 0.002 and z3 < 0.002
    assert w3 < w2 and z3 < z2


def test_aerodynamic_table_reproduces_the_linear_law_through_the_fmu(fmu, runs):
    """C_A(alpha), C_N(alpha) from aero.table: a table of the linear law flies case 6a."""
    c, linear = runs["case06a"]
    alphas = np.linspace(0.0, math.pi / 2, 9)
    table = tuple((a, 0.85, 0.85 * a) for a in alphas)
    tabled = dataclasses.replace(c, params=c.params.with_values({"aero.table": table,
                                                                 "chute[1].CA": 0.1,
                                                                 "chute[2].CN_alpha": 5.0}))
    result = run_case_fmu(tabled, fmu)
    for output in c.reference["compare"]:
        np.testing.assert_allclose(history(result, output), history(linear, output),
                                   rtol=1e-9, atol=1e-12)


def test_constant_normal_force_term_is_a_trim_offset(runs):
    """C_N0 + C_N_alpha·alpha with C_N0 = -C_N_alpha·alpha_trim is case 7's law."""
    from parafmu.model.simulation import Simulator
    c, result = runs["case07"]
    chute = c.params.chutes[0]
    shifted = c.params.with_values({
        **{f"chute[{i}].alpha_trim": 0.0 for i in (1, 2)},
        **{f"chute[{i}].CN0": -chute.CN_alpha * chute.alpha_trim for i in (1, 2)}})
    direct = Simulator(shifted).run(c.stop_time, c.step)
    np.testing.assert_allclose(direct["chute[1].flyout"], result["chute[1].flyout"], rtol=1e-9)


def test_aerodynamic_table_rows_are_checked():
    from parafmu.model.parameters import ParameterError, Parameters
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({"aero.table": ((0.0, 0.85, 0.0), (0.0, 0.85, 0.1))})
    assert info.value.name == "aero.table[2]" and "increasing" in str(info.value)
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({"aero.table": ((0.0, 0.85),)})
    assert info.value.name == "aero.table[1]"
