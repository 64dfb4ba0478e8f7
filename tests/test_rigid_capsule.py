"""The capsule as a rigid body (``capsule.model = rigid``) against independent references
(``tests/capsule_references.py``: closed forms and separate scipy integrations of the
reduced equations, which import nothing of parafmu).

* torque-free rotation: energy and angular momentum, the intermediate axis's growth,
  the symmetric top's precession;
* the free capsule's aerodynamics: heat shield first at the terminal speed, a glide at
  the trim angle, the pitch oscillation against a planar integration;
* the capsule hanging under a canopy on a rigid riser from an attach point above its
  CG, against the planar Lagrangian integration;
* attach loads: each attach point's load is its risers' pull, and the capsule turns by
  their moments about the CG;
* the external force and moment inputs; a rigid capsule with its risers at the CG moves
  like the point capsule.
"""

import dataclasses
import math

import numpy as np
import pytest

import capsule_references as ref
from parafmu.model.dynamics import f
from parafmu.model.layout import attitude, body_count
from parafmu.model.parameters import (AeroParameters, AtmosphereParameters,
                                      CapsuleParameters, ChuteParameters,
                                      EnvironmentParameters, InitParameters, Parameters,
                                      ParameterError, RiserParameters, SolverParameters)
from parafmu.model.simulation import Simulator

G0 = 9.80665


def rigid(mass=9500.0, inertia=(2.2e4, 2.2e4, 2.6e4), **changes):
    """A rigid capsule's parameters."""
    return dataclasses.replace(CapsuleParameters(), model=1, mass=mass,
                               inertia_xx=inertia[0], inertia_yy=inertia[1],
                               inertia_zz=inertia[2], **changes)


def quaternion_of(records):
    """The attitude quaternions of a run's records (from its Euler-angle outputs)."""
    return np.array([ref.euler_321_to_quat(psi, theta, phi) for phi, theta, psi in
                     zip(records["capsule.phi"], records["capsule.theta"],
                         records["capsule.psi"])])


def rates_of(records):
    return np.column_stack([records["capsule.p"], records["capsule.q"], records["capsule.r"]])


# ---------------------------------------------------------------------------------
# Torque-free rotation (no canopy, no gravity, no capsule aerodynamics)
# ---------------------------------------------------------------------------------

def spinning(inertia, rates, products=(0.0, 0.0, 0.0), step=1e-3):
    capsule = rigid(inertia=inertia, inertia_xy=products[0], inertia_xz=products[1],
                    inertia_yz=products[2])
    init = dataclasses.replace(InitParameters(), h=5000.0, p=rates[0], q=rates[1], r=rates[2],
                               phi=0.1, theta=-0.2, psi=0.3)
    return Parameters(chutes=(), capsule=capsule, init=init,
                      environment=EnvironmentParameters(gravity=0.0),
                      solver=SolverParameters(max_step=step))


def test_torque_free_body_conserves_energy_and_angular_momentum():
    params = spinning((1200.0, 2000.0, 2600.0), (0.4, -0.3, 0.7), products=(50.0, -80.0, 30.0))
    run = Simulator(params).run(60.0, 0.05)
    inertia = params.inertia
    omega = rates_of(run)
    R = np.array([ref.quat_to_dcm(q) for q in quaternion_of(run)])
    energy = 0.5 * np.einsum("ki,ij,kj->k", omega, inertia, omega)
    momentum = np.einsum("kij,jl,kl->ki", R, inertia, omega)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-9
    assert np.max(np.linalg.norm(momentum - momentum[0], axis=1)) \
        < 1e-9 * np.linalg.norm(momentum[0])
    # the attitude itself against the reference integration of Euler's equations
    truth = ref.torque_free(inertia, omega[0], quaternion_of(run)[0], run["time"])
    assert np.max(np.abs(omega - truth["omega_body"])) < 1e-8
    R_truth = np.array([ref.quat_to_dcm(q) for q in truth["quaternion"]])
    assert np.max(np.abs(R - R_truth)) < 1e-8


def test_spin_about_the_intermediate_axis_grows_at_the_closed_form_rate_and_flips():
    I1, I2, I3 = 1000.0, 2000.0, 3000.0
    spin, kick = 2.0, 1e-7
    run = Simulator(spinning((I1, I2, I3), (kick, spin, 0.0))).run(30.0, 0.01)
    sigma = ref.intermediate_axis_growth_rate(I1, I2, I3, spin)
    early = run["time"] <= 4.0   # still linear: kick·cosh(σt) < 1e-3 spin
    growth = kick * np.cosh(sigma * run["time"][early])
    assert np.max(np.abs(run["capsule.p"][early] / growth - 1.0)) < 1e-5
    assert np.min(run["capsule.q"]) < -0.99 * spin   # it flips


def test_symmetric_top_precesses_at_the_closed_form_rate():
    transverse, axial = 2000.0, 3000.0
    wx, wz = 0.2, 1.0
    run = Simulator(spinning((transverse, transverse, axial), (wx, 0.0, wz))).run(60.0, 0.05)
    rate = ref.symmetric_top_precession(transverse, axial, wz, wx)["body_rate"]
    assert rate == pytest.approx((axial - transverse) / transverse * wz, rel=1e-15)
    t = run["time"]
    # the body rate normal to z turns about z at -rate (Euler: p' = -rate q, q' = rate p)
    assert np.max(np.abs(run["capsule.p"] - wx * np.cos(rate * t))) < 1e-9
    assert np.max(np.abs(run["capsule.q"] - wx * np.sin(rate * t))) < 1e-9
    assert np.max(np.abs(run["capsule.r"] - wz)) < 1e-12


# ---------------------------------------------------------------------------------
# The free capsule's own aerodynamics
# ---------------------------------------------------------------------------------

RHO, AREA, LENGTH, MASS, PITCH_INERTIA = 1.2, 19.6, 5.0, 9500.0, 2.2e4
STABLE = ((0.0, 1.3, 0.0, 0.0), (0.5, 1.25, 0.2, -0.12), (1.0, 1.0, 0.4, -0.2),
          (math.pi, 0.8, 0.0, 0.0))


def free_capsule(table, theta, v_d, v_n=0.0, Cmq=-2.0, step=0.005):
    capsule = rigid(mass=MASS, inertia=(PITCH_INERTIA, PITCH_INERTIA, 2.6e4),
                    aero_ref_area=AREA, aero_ref_length=LENGTH, aero_Cmq=Cmq,
                    aero_table=table)
    init = dataclasses.replace(InitParameters(), h=30000.0, theta=theta, v_d=v_d, v_n=v_n)
    return Parameters(chutes=(), capsule=capsule, init=init,
                      atmosphere=AtmosphereParameters(model=0, rho0=RHO),
                      solver=SolverParameters(max_step=step))


def test_a_statically_stable_capsule_released_tilted_settles_heat_shield_first():
    speed = ref.terminal_speed_axial(MASS, G0, RHO, AREA, STABLE[0][1])
    run = Simulator(free_capsule(STABLE, math.radians(20.0), 0.9 * speed)).run(150.0, 0.05)
    end = run[-1]
    assert end["capsule.alpha_total"] < 1e-6
    assert end["capsule.tilt"] < 1e-6
    assert abs(math.hypot(end["capsule.v_n"], end["capsule.v_d"]) / speed - 1.0) < 1e-6
    assert end["capsule.drag"] == pytest.approx(MASS * G0, rel=1e-6)


def test_a_capsule_trimmed_off_zero_glides_at_its_trim_angle():
    trimmed = ((0.0, 1.3, 0.0, 0.06), (0.3, 1.25, 0.15, 0.0), (0.6, 1.1, 0.3, -0.06),
               (math.pi, 0.8, 0.0, 0.0))
    alpha0 = ref.trim_angle(trimmed)
    assert alpha0 == pytest.approx(0.3, rel=1e-12)
    speed = ref.glide_speed(MASS, G0, RHO, AREA, 1.25, 0.15)
    run = Simulator(free_capsule(trimmed, -0.05, 0.95 * speed, v_n=5.0)).run(150.0, 0.05)
    end = run[-1]
    assert end["capsule.alpha_total"] == pytest.approx(alpha0, abs=1e-6)
    assert abs(math.hypot(end["capsule.v_n"], end["capsule.v_d"]) / speed - 1.0) < 1e-6


def test_pitch_oscillation_follows_the_planar_integration():
    speed = ref.terminal_speed_axial(MASS, G0, RHO, AREA, STABLE[0][1])
    theta0, Cmq = 0.05, -0.3
    times = np.arange(0.0, 20.0 + 1e-9, 0.05)
    run = Simulator(free_capsule(STABLE, theta0, speed, Cmq=Cmq, step=0.002)).run(20.0, 0.05)
    truth = ref.free_capsule_planar(MASS, PITCH_INERTIA, AREA, LENGTH, STABLE, Cmq, RHO, G0,
                                    (0.0, 0.0, 0.0, speed, theta0, 0.0), times)
    assert np.max(np.abs(run["capsule.theta"] - truth["theta"])) < 1e-7 * theta0 * 100
    assert np.max(np.abs(run["capsule.alpha_total"] - truth["alpha_T"])) < 1e-5 * theta0
    # and the linear pitch-plunge modes of that descent hold its frequency
    slope = (STABLE[1][3] - STABLE[0][3]) / STABLE[1][0]
    normal = (STABLE[1][2] - STABLE[0][2]) / STABLE[1][0]
    modes = ref.short_period(MASS, PITCH_INERTIA, AREA, LENGTH, RHO, speed, STABLE[0][1],
                             normal, slope, Cmq)
    frequency = max(np.abs(np.imag(modes["eigenvalues"])))
    crossings = times[1:][np.diff(np.sign(run["capsule.theta"])) != 0]
    measured = math.pi / np.mean(np.diff(crossings))
    assert measured == pytest.approx(frequency, rel=2e-3)


# ---------------------------------------------------------------------------------
# The capsule hanging under a canopy (rigid riser, prescribed aerodynamics)
# ---------------------------------------------------------------------------------

HANG = dict(m0=2000.0, I_yy=3000.0, m1=100.0, L=20.0, l=1.5, S=200.0, CA=0.8,
            CN_alpha=0.6)


def hanging(beta0, theta0, l=HANG["l"], I_yy=HANG["I_yy"]):
    q_bar = (HANG["m0"] + HANG["m1"]) * G0 / (HANG["S"] * HANG["CA"])   # steady descent
    chute = dataclasses.replace(ChuteParameters(), mass=HANG["m1"], area=HANG["S"],
                                CA=HANG["CA"], CN_alpha=HANG["CN_alpha"],
                                riser_length=HANG["L"], init_flyout=abs(beta0),
                                init_azimuth=0.0 if beta0 >= 0 else math.pi, attach=1)
    capsule = rigid(mass=HANG["m0"], inertia=(I_yy, I_yy, 4000.0), attach=((0.0, 0.0, -l),))
    init = dataclasses.replace(InitParameters(), h=20000.0, v_d=50.0, theta=theta0)
    params = Parameters(chutes=(chute,), capsule=capsule, init=init,
                        aero=dataclasses.replace(AeroParameters(), angle=1, q_fixed=q_bar),
                        riser=RiserParameters(model=0),
                        solver=SolverParameters(max_step=0.002))
    return params, q_bar


def test_hanging_capsule_swings_and_rocks_as_the_planar_lagrangian_integration():
    beta0, theta0 = 0.15, -0.05
    params, q_bar = hanging(beta0, theta0)
    run = Simulator(params).run(20.0, 0.05)
    truth = ref.hanging_capsule_nonlinear(HANG["m0"], HANG["I_yy"], HANG["m1"], HANG["L"],
                                          HANG["l"], q_bar, HANG["S"], HANG["CA"],
                                          HANG["CN_alpha"], G0, beta0, theta0, run["time"])
    attach_n = run["capsule.r_n"] - HANG["l"] * np.sin(run["capsule.theta"])
    attach_d = run["capsule.r_d"] - HANG["l"] * np.cos(run["capsule.theta"])
    beta = np.arctan2(run["chute[1].r_n"] - attach_n, -(run["chute[1].r_d"] - attach_d))
    assert np.max(np.abs(run["capsule.theta"] - truth["theta"])) < 1e-6
    assert np.max(np.abs(beta - truth["beta"])) < 1e-6
    assert np.max(np.abs(run["capsule.r_n"] - truth["x_N"])) < 1e-5
    assert np.max(np.abs(run["chute[1].tension"] / truth["tension"] - 1.0)) < 1e-6


# ---------------------------------------------------------------------------------
# Attach loads, external loads, the point capsule as a limit
# ---------------------------------------------------------------------------------

def two_point_capsule():
    points = ((1.0, 0.2, -1.2), (-0.8, -0.5, -1.0))
    chutes = tuple(dataclasses.replace(ChuteParameters(), attach=k + 1, init_flyout=0.3,
                                       init_azimuth=k * 2.5) for k in range(2))
    init = dataclasses.replace(InitParameters(), v_d=40.0, q=0.05, phi=0.1)
    return Parameters(chutes=chutes, capsule=rigid(attach=points, inertia_xz=300.0),
                      init=init)


def test_attach_loads_are_the_risers_pull_and_turn_the_capsule_about_its_cg():
    params = two_point_capsule()
    sim = Simulator(params)
    sim.run(3.0, 0.05)
    y = dict(zip(sim.names, sim.y))
    q = attitude(sim.x, 2)[:4]
    R = ref.quat_to_dcm(q)
    omega = attitude(sim.x, 2)[4:]
    moment = np.zeros(3)
    for k, point in enumerate(params.capsule.attach, start=1):
        load = np.array([y[f"capsule.attach[{k}].force_{a}"] for a in "xyz"])
        canopy = np.array([y[f"chute[{k}].r_{a}"] for a in "ned"])
        end = np.array([y[f"capsule.r_{a}"] for a in "ned"]) + R @ np.array(point)
        axis = (canopy - end) / np.linalg.norm(canopy - end)
        assert R @ load == pytest.approx(y[f"chute[{k}].tension"] * axis, rel=1e-12, abs=1e-9)
        moment += np.cross(point, load)
    for k in range(3, 9):
        assert [y[f"capsule.attach[{k}].force_{a}"] for a in "xyz"] == [0.0, 0.0, 0.0]
    rates = f(sim.time, sim.x, sim.u, params)
    turn = attitude(rates, 2)[4:]
    inertia = params.inertia
    assert inertia @ turn == pytest.approx(moment - np.cross(omega, inertia @ omega),
                                           rel=1e-10, abs=1e-9 * np.linalg.norm(moment))


def test_external_moment_spins_the_capsule_up_at_m_over_i():
    params = spinning((1500.0, 1500.0, 2500.0), (0.0, 0.0, 0.0))
    sim = Simulator(params, loads=(0.0, 0.0, 0.0, 0.0, 0.0, 500.0))
    run = sim.run(10.0, 0.1)
    assert run["capsule.r"] == pytest.approx(500.0 / 2500.0 * run["time"], rel=1e-12, abs=1e-15)
    assert np.max(np.abs(run["capsule.p"])) == 0.0


def test_external_force_accelerates_a_point_capsule_and_a_rigid_one_alike():
    for capsule in (CapsuleParameters(), rigid()):
        params = Parameters(chutes=(), capsule=capsule,
                            environment=EnvironmentParameters(gravity=0.0))
        sim = Simulator(params, loads=(950.0, -190.0, 0.0, 0.0, 0.0, 0.0))
        run = sim.run(2.0, 0.1)
        m = capsule.mass
        assert run["capsule.v_n"][-1] == pytest.approx(950.0 / m * 2.0, rel=1e-12)
        assert run["capsule.r_e"][-1] == pytest.approx(-0.5 * 190.0 / m * 4.0, rel=1e-12)


def test_rigid_capsule_with_its_risers_at_the_cg_moves_like_the_point_capsule():
    chutes = tuple(dataclasses.replace(ChuteParameters(), init_flyout=0.2 + 0.1 * k,
                                       init_azimuth=2.0 * k) for k in range(2))
    point = Parameters(chutes=chutes, init=dataclasses.replace(InitParameters(), v_d=30.0))
    solid = dataclasses.replace(point, capsule=rigid(mass=point.capsule.mass))
    a = Simulator(point).run(20.0, 0.05)
    b = Simulator(solid).run(20.0, 0.05)
    for name in ("capsule.r_n", "capsule.r_d", "chute[1].r_e", "chute[2].tension", "h"):
        scale = np.max(np.abs(a[name]))
        assert np.max(np.abs(a[name] - b[name])) <= 1e-10 * scale, name
    assert np.max(np.abs(b["capsule.p"])) == 0.0 and np.max(np.abs(b["capsule.tilt"])) == 0.0


@pytest.mark.parametrize("change, name", [
    (dict(capsule=dataclasses.replace(CapsuleParameters(), aero_table=((0.0, 1.0, 0.0, 0.0),))),
     "capsule.aero_table"),
    (dict(init=dataclasses.replace(InitParameters(), theta=0.1)), "init.theta"),
    (dict(capsule=rigid(inertia=(1000.0, 1000.0, 2500.0))), "capsule.inertia_zz"),
    (dict(capsule=rigid(inertia_xy=3e4)), "capsule.inertia_xy"),
    (dict(capsule=rigid(), riser=RiserParameters(model=2)), "riser.model"),
    (dict(capsule=rigid(), chutes=(dataclasses.replace(ChuteParameters(), attach=1),)),
     "chute[1].attach"),
])
def test_what_the_point_capsule_or_a_body_cannot_have_is_refused_by_name(change, name):
    with pytest.raises(ParameterError) as error:
        Parameters(**change)
    assert error.value.name == name


@pytest.mark.parametrize("riser", [0, 1])
def test_equilibrium_start_hangs_a_capsule_with_an_offset_attach_point_below_it(riser):
    """Statics: the riser's line passes through the CG, so a capsule whose attach point
    sits δ across and l above its CG (body axes) hangs pitched by atan(δ/l)."""
    offset, height = 0.4, 1.6
    chute = dataclasses.replace(ChuteParameters(), attach=1, init_flyout=0.05)
    init = dataclasses.replace(InitParameters(), v_d=30.0, equilibrium=True)
    params = Parameters(chutes=(chute,), init=init, riser=RiserParameters(model=riser),
                        capsule=rigid(attach=((offset, 0.0, -height),)))
    sim = Simulator(params)
    y = dict(zip(sim.names, sim.y))
    assert y["capsule.theta"] == pytest.approx(math.atan2(offset, height), abs=1e-9)
    assert abs(y["capsule.phi"]) < 1e-9 and y["chute[1].flyout"] < 1e-9
    # and it stays there: no body accelerates relative to another
    run = sim.run(5.0, 0.05)
    assert np.max(np.abs(run["capsule.theta"] - math.atan2(offset, height))) < 1e-8


def harnessed(leg_stiffness):
    """The hanging capsule with its riser on a 3-leg harness: legs of 2 m from attach
    points 1 m across and 1 m above the CG, so that the confluence, the pivot, is
    1 + √3 m above the CG (a light one, 10 g, to leave the legs' compliance alone)."""
    params, q_bar = hanging(0.15, 0.0)
    points = tuple((math.cos(a), math.sin(a), -1.0) for a in np.radians([0.0, 120.0, 240.0]))
    from parafmu.model.parameters import HarnessParameters
    chute = dataclasses.replace(params.chutes[0], attach=0)
    return dataclasses.replace(
        params, chutes=(chute,), capsule=dataclasses.replace(params.capsule, attach=points),
        harness=HarnessParameters(legs=3, leg_length=2.0, leg_stiffness=leg_stiffness,
                                  leg_damping=0.0, confluence_mass=0.01)), q_bar


@pytest.mark.slow
def test_a_harnessed_capsule_pivots_about_its_confluence_within_the_legs_compliance():
    """With stiff legs the capsule hangs from the confluence as from an attach point
    1 + √3 m above its CG: the pitch follows the planar reference with l = that height,
    the difference falling as the legs' compliance 1/k (tenfold per decade)."""
    errors = []
    for stiffness in (1e6, 1e7):
        params, q_bar = harnessed(stiffness)
        run = Simulator(params).run(10.0, 0.05)
        truth = ref.hanging_capsule_nonlinear(HANG["m0"], HANG["I_yy"], HANG["m1"], HANG["L"],
                                              1.0 + math.sqrt(3.0), q_bar, HANG["S"],
                                              HANG["CA"], HANG["CN_alpha"], G0, 0.15, 0.0,
                                              run["time"])
        errors.append(np.max(np.abs(run["capsule.theta"] - truth["theta"])))
        # the legs carry the riser's pull between them
        legs = sum(run[f"harness.leg[{k}].tension"] for k in (1, 2, 3))
        assert np.all(legs > 0.0)
    scale = np.max(np.abs(truth["theta"]))
    assert errors[1] < 0.15 * errors[0]          # first order in the compliance
    assert errors[1] < 0.05 * scale
