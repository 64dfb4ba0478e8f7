"""Trims of systems the verification cases do not cover, against independent references.

The system is Orion-like: a 20,000 lb capsule under N mains of 116 ft and 300 lb
(C_A 0.85, C_N_alpha 0.5/rad, C_N_alphadot 0.3, alpha_trim 12 deg), 150 ft elastic
risers, wind-angle aerodynamics, the US 1976 atmosphere, 10,000 ft. The references
here are written in the test: the US 1976 troposphere, a force balance of one canopy
and of the capsule solved with scipy, the model's right-hand side called directly,
and the built FMU run through fmpy.
"""

import dataclasses
import math

import fmpy
import numpy as np
import pytest
from scipy.optimize import fsolve

from parafmu.app.runner import start_values
from parafmu.linearize.sweep import sweep
from parafmu.linearize.trim import TrimError, trim
from parafmu.model.dynamics import f
from parafmu.model.parameters import FT, G0, LBM, ChuteParameters, Parameters

D0 = 116 * FT
LENGTH = 150 * FT
ALPHA_TRIM = math.radians(12.0)
CN_ALPHA = 0.5
CA = 0.85


def orion(n, **values):
    """The Orion-like system with N canopies spread evenly in azimuth."""
    chute = ChuteParameters(mass=300 * LBM, area=math.pi * D0**2 / 4, D0=D0, CA=CA,
                            CN_alpha=CN_ALPHA, CN_alphadot=0.3, alpha_trim=ALPHA_TRIM,
                            riser_length=LENGTH, init_flyout=ALPHA_TRIM)
    chutes = tuple(dataclasses.replace(chute, init_azimuth=2 * math.pi * k / n)
                   for k in range(n))
    return Parameters(chutes=chutes).with_values({
        "capsule.mass": 20000 * LBM, "atmosphere.model": "us1976", "init.h": 10000 * FT,
        "aero.angle": "wind", "riser.model": "elastic", **values})


def kind_for(n):
    # one canopy glides at its trim angle; a cluster descends in a cone
    return "glide" if n == 1 else "flyout"


def us1976_troposphere(h):
    """US Standard Atmosphere 1976 below 11 km: density [kg/m3] at geometric h [m]."""
    r0, g0, m0, r_star = 6356766.0, 9.80665, 0.0289644, 8.31432
    geopotential = r0 * h / (r0 + h)
    temperature = 288.15 - 0.0065 * geopotential
    pressure = 101325.0 * (288.15 / temperature) ** (g0 * m0 / (r_star * -0.0065))
    return pressure * m0 / (r_star * temperature)


def force_balance(p):
    """Speed, flyout angle and riser tension of the trim, from the balance of a canopy
    (axial and normal to its riser) and of the capsule, solved here.

    Cluster (N >= 2, vertical descent, canopy at flyout phi, alpha = phi):
        capsule:        N T cos(phi) = m0 g
        canopy, axial:  q S C_A - m g cos(phi) - T = 0
        canopy, normal: q S C_N_alpha (phi - alpha_trim) - m g sin(phi) = 0
    One canopy (glide, riser vertical, alpha = alpha_trim): T = m0 g, q S C_A = W.
    q = rho V^2 / 2 at the canopy's altitude h + (L + T/k) cos(phi).
    """
    n, chute = p.n_chutes, p.chutes[0]
    m0, m, s, k = p.capsule.mass, chute.mass, chute.area, chute.riser_stiffness

    def q(speed, phi, tension):
        return 0.5 * us1976_troposphere(p.init.h + (LENGTH + tension / k) * math.cos(phi)) \
            * speed**2

    if n == 1:
        tension = m0 * G0
        speed = fsolve(lambda v: q(v[0], 0.0, tension) * s * CA - (m0 + m) * G0,
                       [10.0], xtol=1e-12)[0]
        return speed, 0.0, tension

    def equations(z):
        speed, phi, tension = z
        qs = q(speed, phi, tension) * s
        return [(n * tension * math.cos(phi) - m0 * G0) / (m0 * G0),
                (qs * CA - m * G0 * math.cos(phi) - tension) / (m0 * G0),
                (qs * CN_ALPHA * (phi - ALPHA_TRIM) - m * G0 * math.sin(phi)) / (m0 * G0)]

    speed, phi, tension = fsolve(equations, [9.0, ALPHA_TRIM, m0 * G0 / n], xtol=1e-12)
    return speed, phi, tension


def reference_state(p):
    """The trim state built from :func:`force_balance` (capsule at init.h)."""
    speed, phi, tension = force_balance(p)
    n = p.n_chutes
    x = np.zeros(6 * (n + 1))
    x[2] = -p.init.h
    velocity = (np.array([0.0, math.sin(ALPHA_TRIM), math.cos(ALPHA_TRIM)]) * speed
                if n == 1 else np.array([0.0, 0.0, speed]))
    stretched = LENGTH + tension / p.chutes[0].riser_stiffness
    for i in range(n + 1):
        x[6 * i + 3:6 * i + 6] = velocity
    for i, c in enumerate(p.chutes, start=1):
        e = np.array([math.sin(phi) * math.cos(c.init_azimuth),
                      math.sin(phi) * math.sin(c.init_azimuth), -math.cos(phi)])
        x[6 * i:6 * i + 3] = x[0:3] + stretched * e
    return x


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_trim_equals_the_independent_force_balance(n):
    p = orion(n)
    t = trim(p, kind_for(n))
    speed, phi, tension = force_balance(p)
    y = t.outputs()
    assert np.linalg.norm(t.state[3:6]) == pytest.approx(speed, rel=1e-9)
    if n == 1:
        # the glide flies its trim angle, the riser vertical
        assert math.atan2(abs(t.state[4]), t.state[5]) == pytest.approx(ALPHA_TRIM, abs=1e-9)
    for i in range(1, n + 1):
        assert y[f"chute[{i}].flyout"] == pytest.approx(phi, abs=1e-9)
        assert y[f"chute[{i}].tension"] == pytest.approx(tension, rel=1e-8)
    # every body's acceleration, from the model's right-hand side called here
    xdot = f(0.0, t.state, np.zeros(3), p)
    for b in range(n + 1):
        assert np.linalg.norm(xdot[6 * b + 3:6 * b + 6]) <= 1e-10 * G0
        assert np.allclose(xdot[6 * b:6 * b + 3], t.state[3:6], rtol=0, atol=1e-12)
    # the reported residual is of that size; the table shows every body's
    assert t.residual <= 1e-11
    table = t.table().set_index("quantity")
    assert table.loc["capsule residual acceleration", "SI"] <= 1e-10 * G0
    assert table.loc[f"chute[{n}] residual acceleration", "report unit"] == "g"


@pytest.mark.parametrize("guess", [6.0, 9.188, 12.0, 15.0])
def test_flyout_trim_solves_the_descent_speed_whatever_the_guess(guess):
    """The issue's guesses left the capsule accelerating at +5.6 ... -16.3 m/s2."""
    p = orion(3, **{"init.v_d": guess})
    t = trim(p, "flyout")
    speed, phi, _ = force_balance(p)
    assert t.state[5] == pytest.approx(speed, rel=1e-9)
    assert speed == pytest.approx(9.188, abs=5e-4)
    xdot = f(0.0, t.state, np.zeros(3), p)
    assert abs(xdot[5]) <= 1e-10 * G0


def test_descent_from_the_default_parameters_starts_at_the_terminal_speed():
    """init.v_d = 0: the closed-form terminal speed is the first guess (constant density:
    the trim's speed is that closed form itself)."""
    p = Parameters()
    assert p.init.v_d == 0.0
    t = trim(p, "descent")
    area = sum(c.area for c in p.chutes)
    speed = math.sqrt(2 * p.total_mass * G0 / (p.atmosphere.rho0 * area * p.chutes[0].CA))
    assert t.state[5] == pytest.approx(speed, rel=1e-9)


def test_tolerance_is_relative_and_exposed():
    p = orion(3)
    t = trim(p, "flyout", tolerance=1e-6)
    assert t.tolerance == 1e-6 and t.residual <= 1e-11
    with pytest.raises(TrimError, match=r"residual .* \(tolerance 1e-30\)"):
        trim(p, "flyout", tolerance=1e-30)


def test_cn_alphadot_sweep_of_nine_values_succeeds_at_every_value():
    """C_N_alphadot does not enter the equilibrium: every trim of the sweep is the same
    force balance (the issue: 6 of 9 trims raised TrimError)."""
    p = orion(3)
    values = np.linspace(-0.2, 0.6, 9)
    table = sweep(p, values, "flyout")
    assert sorted(set(table["CN_alphadot"].round(12))) == pytest.approx(list(values))
    reference = reference_state(p)
    for value in values:
        t = trim(p.with_values({f"chute[{i}].CN_alphadot": value for i in (1, 2, 3)}),
                 "flyout")
        assert np.max(np.abs(t.state - reference)) <= 1e-8 * LENGTH
        assert t.residual <= 1e-11
        rows = table[np.isclose(table["CN_alphadot"], value)]
        assert len(rows) == len(rows["track"].unique()) >= 10


def _fmu_start(p, x, nudge=0.0, **extra):
    """FMU start values holding state x with the air moving up through the system at
    its speed: the bodies at rest, at a constant altitude and density. ``nudge``: the
    smallest flyout angle given (see the hold test)."""
    n = p.n_chutes
    v = x[3:6]
    values = {"init.h": -x[2], "init.v_n": 0.0, "init.v_e": 0.0, "init.v_d": 0.0,
              "windfield.n": -v[0], "windfield.e": -v[1], "windfield.d": -v[2]}
    for i in range(1, n + 1):
        d = x[6 * i:6 * i + 3] - x[0:3]
        values[f"chute[{i}].init_flyout"] = max(math.atan2(math.hypot(d[0], d[1]), -d[2]),
                                                nudge)
        values[f"chute[{i}].init_azimuth"] = math.atan2(d[1], d[0])
    values.update(extra)
    return start_values(p.with_values(values))


def _run(fmu, start, n, stop, step=0.01):
    names = ["capsule.a_n", "capsule.a_e", "capsule.a_d"]
    for body in ["capsule"] + [f"chute[{i}]" for i in range(1, n + 1)]:
        names += [f"{body}.{c}" for c in ("r_n", "r_e", "r_d", "v_n", "v_e", "v_d")]
    r = fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=step,
                          start_values=start, output=names)
    assert r["time"][-1] == pytest.approx(stop)
    return r


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_fmu_run_from_the_trim_holds_it(fmu_factory, n):
    """Started from the trim (its speed as an updraft, its canopy angles, the FMU's own
    equilibrium solve for the riser stretches), every body of the FMU keeps an
    acceleration below 1e-6 g over 10 s, and the FMU's start is the trim's state.

    (Descending through the US 1976 air instead, the density grows and the system
    decelerates by about V^2/(2 H) = 5e-4 g, H the density's scale height: the trim
    is the equilibrium at its altitude.)

    The FMU's equilibrium solve (model/initial.py) started from an exactly vertical
    riser stops at 1.2e-6 m/s2 for the single canopy and refuses (its tolerance is an
    absolute 1e-8): its start is nudged 1e-7 rad off the vertical; where it ends is
    checked against the trim below.
    """
    p = orion(n)
    t = trim(p, kind_for(n))
    fmu = fmu_factory(n)
    r = _run(fmu, _fmu_start(p, t.state, nudge=1e-7, **{"init.equilibrium": True}), n, 10.0)
    capsule = np.column_stack([r["capsule.a_n"], r["capsule.a_e"], r["capsule.a_d"]])
    assert np.max(np.linalg.norm(capsule, axis=1)) <= 1e-6 * G0
    every = 10        # canopy accelerations: velocity differences over 0.1 s
    for i in range(1, n + 1):
        v = np.column_stack([r[f"chute[{i}].v_{a}"] for a in "ned"])[::every]
        dt = np.diff(r["time"][::every])[:, None]
        assert np.max(np.linalg.norm(np.diff(v, axis=0) / dt, axis=1)) <= 1e-6 * G0
        # the FMU's start: the trim's canopy positions relative to the capsule
        start = np.array([r[f"chute[{i}].r_{a}"][0] - r[f"capsule.r_{a}"][0] for a in "ned"])
        assert np.max(np.abs(start - (t.state[6 * i:6 * i + 3] - t.state[0:3]))) <= 1e-6


def test_cli_takes_the_tolerance(capsys):
    from parafmu.app.cli import main
    from conftest import CASES
    case07 = str(CASES / "case07_flyout.toml")
    assert main(["trim", case07, "--tolerance", "1e-12"]) == 0
    out = capsys.readouterr().out
    assert "trim tolerance" in out and "common acceleration (q prescribed: not balanced)" in out
    assert main(["modes", case07, "--tolerance", "1e-30"]) == 1
    err = capsys.readouterr().err
    assert "flyout trim not found: residual" in err and "(tolerance 1e-30)" in err
