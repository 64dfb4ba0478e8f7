"""Trim, linearisation, modes, margins and the black-box FMU linearisation of a rigid
capsule (``capsule.model = rigid``) against independent references
(``tests/capsule_references.py``: the hanging capsule's hand-derived Lagrangian M, C, K,
the torque-free symmetric top; statics; the point capsule's own results).

* the hanging capsule (one canopy on a rigid riser ending l above the CG, geometric
  aerodynamics at a fixed q): the pendulum and the capsule's rocking in each vertical
  plane are the Lagrangian linearisation's, with and without C_Nα̇;
* with every riser at the CG the canopies' modes are the point capsule's, the
  capsule's free rotation a symmetry;
* a capsule whose attach point sits δ across and l above its CG trims at atan(δ/l);
* a harness of stiff legs: the capsule pivots about the confluence, the modes
  converging to the Lagrangian linearisation of the capsule and confluence as one
  body as the legs stiffen, the error ∝ 1/k;
* the new modes' names; the loop of the margins; the built FMU as a black box; the
  command line on a rigid-capsule case file.
"""

import dataclasses
import json
import math

import control
import numpy as np
import pytest

import capsule_references as ref
from conftest import case
from parafmu.app.cli import main
from parafmu.linearize.blackbox import fmu_state_matrix, reduced_coordinates
from parafmu.linearize.margins import loop_transfer_function
from parafmu.linearize.modes import linearize, modes
from parafmu.linearize.poles import physical_poles, symmetry_subspace
from parafmu.linearize.trim import trim
from parafmu.model.parameters import (AeroParameters, AtmosphereParameters,
                                      CapsuleParameters, ChuteParameters,
                                      HarnessParameters, InitParameters, Parameters,
                                      RiserParameters)

G0 = 9.80665
#: The hanging capsule (SI): capsule, canopy, riser, prescribed aerodynamics.
M0, I_T, I_A, M1, L, S, CA, CN_ALPHA = 2000.0, 3000.0, 4000.0, 100.0, 20.0, 200.0, 0.8, 0.6
#: Constant density (the C_Nα̇ term's V = √(2q/ρ)) and the C_Nα̇ reference length.
RHO, REF_LENGTH = 1.0, 16.0


def rigid(attach, inertia=(I_T, I_T, I_A), mass=M0):
    return dataclasses.replace(CapsuleParameters(), model=1, mass=mass,
                               inertia_xx=inertia[0], inertia_yy=inertia[1],
                               inertia_zz=inertia[2], attach=attach)


def steady_q(mass):
    """The prescribed q whose axial force carries the weight: q·S·C_A = m·g."""
    return mass * G0 / (S * CA)


def prescribed(capsule, chutes, mass, harness=HarnessParameters(), riser=0):
    """A rigid capsule under canopies with the geometric aerodynamics at the steady q."""
    return Parameters(chutes=chutes, capsule=capsule, harness=harness,
                      init=dataclasses.replace(InitParameters(), h=1000.0, v_d=50.0),
                      aero=dataclasses.replace(AeroParameters(), angle=1,
                                               q_fixed=steady_q(mass)),
                      atmosphere=AtmosphereParameters(model=0, rho0=RHO),
                      riser=RiserParameters(model=riser))


def canopy(cn_alphadot=0.0, attach=1, **changes):
    return dataclasses.replace(ChuteParameters(), mass=M1, area=S, CA=CA, CN_alpha=CN_ALPHA,
                               CN_alphadot=cn_alphadot, ref_length=REF_LENGTH,
                               riser_length=L, attach=attach, **changes)


def hanging(l=1.5, cn_alphadot=0.0):
    """The hanging capsule: one canopy on a rigid riser ending l above the CG."""
    return prescribed(rigid(((0.0, 0.0, -l),)), (canopy(cn_alphadot),), M0 + M1)


def lagrangian(l=1.5, cn_alphadot=0.0, m0=M0, inertia=I_T):
    """The reference's oscillatory eigenvalues (pendulum, then rocking)."""
    return ref.hanging_capsule_modes(m0, inertia, M1, L, l, steady_q(m0 + M1), S, CA,
                                     CN_ALPHA, G0, CN_alphadot=cn_alphadot,
                                     ref_length=REF_LENGTH, rho=RHO)["oscillatory"]


def by_name(found):
    return {m.name: m for m in found}


# ---------------------------------------------------------------------------------
# The hanging capsule against the hand-derived Lagrangian linearisation
# ---------------------------------------------------------------------------------

@pytest.mark.parametrize("cn_alphadot", [0.0, 0.3])
def test_hanging_capsule_swings_and_rocks_as_the_lagrangian_linearisation(cn_alphadot):
    point = trim(hanging(cn_alphadot=cn_alphadot))
    linear = linearize(point)
    found = by_name(modes(point, linear))
    assert sorted(found) == ["capsule pitch rock", "capsule roll rock",
                             "pendulum (East-Down)", "pendulum (North-Down)"]
    pendulum, rocking = lagrangian(cn_alphadot=cn_alphadot)
    # the reference's plane is North-Down (pitch); the capsule is axisymmetric, so the
    # East-Down plane (roll) has the same eigenvalues
    for swing, rock in (("pendulum (North-Down)", "capsule pitch rock"),
                        ("pendulum (East-Down)", "capsule roll rock")):
        assert abs(found[swing].eigenvalue - pendulum) <= 1e-6 * abs(pendulum)
        assert abs(found[rock].eigenvalue - rocking) <= 1e-6 * abs(rocking)
    # three rotations for the attitude, named; no zero from the quaternion's norm: the
    # symmetries are the translations, drifts, the turn about the vertical and its spin
    assert linear.nstates == 18 and linear.state_labels[12:] == [
        "capsule_rot_x", "capsule_rot_y", "capsule_rot_z", "capsule_p", "capsule_q",
        "capsule_r"]
    assert symmetry_subspace(np.asarray(linear.A), point.state, point.params).shape[1] == 8
    assert len(physical_poles(np.asarray(linear.A), point.state, point.params)[0]) == 8


def test_with_the_risers_at_the_cg_the_canopy_modes_are_the_point_capsules():
    """Two canopies on elastic risers, the aerodynamics from the air speed: every mode
    of the point capsule, to 1e-9; the rigid capsule turns and spins freely about each
    axis (six more symmetries, no more modes)."""
    chutes = tuple(dataclasses.replace(ChuteParameters(), CN_alphadot=-0.1) for _ in range(2))
    point = Parameters(chutes=chutes, init=dataclasses.replace(InitParameters(), v_d=30.0),
                       riser=RiserParameters(model=1))
    solid = dataclasses.replace(point, capsule=rigid((), mass=point.capsule.mass))
    found, spaces = [], []
    for params in (point, solid):
        equilibrium = trim(params)
        linear = np.asarray(linearize(equilibrium).A)
        found.append(sorted(modes(equilibrium), key=lambda m: m.name))
        spaces.append(symmetry_subspace(linear, equilibrium.state, params).shape[1])
    assert [m.name for m in found[0]] == [m.name for m in found[1]]
    assert len(found[0]) == 12
    for a, b in zip(*found):
        assert abs(a.eigenvalue - b.eigenvalue) <= 1e-9 * abs(a.eigenvalue), a.name
    assert spaces == [3, 3 + 6]


@pytest.mark.parametrize("riser", [0, 1])
def test_a_capsule_with_a_lateral_cg_offset_trims_at_the_statics_hang_angle(riser):
    """Statics: the riser's line passes through the CG, so a capsule whose attach
    point sits δ across and l above its CG (body axes) hangs pitched by atan(δ/l)."""
    offset, height = 0.4, 1.6
    chute = dataclasses.replace(ChuteParameters(), attach=1, init_flyout=0.05)
    params = Parameters(chutes=(chute,), capsule=rigid(((offset, 0.0, -height),)),
                        init=dataclasses.replace(InitParameters(), v_d=30.0),
                        riser=RiserParameters(model=riser))
    point = trim(params)
    y = point.outputs()
    assert y["capsule.theta"] == pytest.approx(math.atan2(offset, height), abs=1e-9)
    assert y["capsule.tilt"] == pytest.approx(math.atan2(offset, height), abs=1e-9)
    assert abs(y["capsule.phi"]) < 1e-9 and y["chute[1].flyout"] < 1e-9
    assert point.residual <= 1e-9 and np.linalg.norm(point.angular_acceleration) < 1e-9
    table = point.table().set_index("quantity")
    assert table.loc["capsule pitch", "SI"] == pytest.approx(math.atan2(offset, height),
                                                            abs=1e-9)


# ---------------------------------------------------------------------------------
# The names of the capsule's and the harness's modes
# ---------------------------------------------------------------------------------

def test_a_capsule_on_two_risers_far_off_its_axis_has_a_yaw_mode():
    """Risers at (0, ±3, -1.5) m: turning the capsule about its axis tilts both (a
    bifilar suspension), and with I_zz (1000 kg m2) under the canopies' 2·m·a² (1800)
    the capsule holds most of the twist's motion: the capsule yaw."""
    chutes = tuple(canopy(attach=k) for k in (1, 2))
    capsule = rigid(((0.0, 3.0, -1.5), (0.0, -3.0, -1.5)), inertia=(I_T, I_T, 1000.0))
    found = by_name(modes(trim(prescribed(capsule, chutes, M0 + 2 * M1))))
    assert {"capsule yaw", "capsule pitch rock", "capsule roll rock"} <= set(found)
    yaw = found["capsule yaw"]
    assert yaw.oscillatory and yaw.omega_n > 1.0 and yaw.family == "capsule"
    assert np.argmax(yaw.shape["axes"]) == 2 and yaw.shape["rotation"] > 0.5


def test_a_maypole_turns_a_free_capsule_which_nutates_as_a_symmetric_top():
    """Case 8's maypole with a rigid capsule whose risers end at its CG: the capsule
    turns with the orbit, ω = Ω about its axis, and its tilt nutates at the torque-free
    symmetric top's body rate (I_a − I_t)/I_t·Ω; the canopies' modes are the point
    capsule's."""
    point = case("case08").params
    solid = point.with_values({"capsule.model": 1, "capsule.inertia_xx": I_T,
                               "capsule.inertia_yy": I_T, "capsule.inertia_zz": I_A})
    found = [modes(trim(params, "maypole")) for params in (point, solid)]
    rate = point.chutes[0].init_azimuth_rate
    (nutation,) = [m for m in found[1] if m.family == "capsule"]
    top = ref.symmetric_top_precession(I_T, I_A, rate)["body_rate"]
    assert abs(nutation.eigenvalue - 1j * top) <= 1e-6 * top
    rest = sorted((m for m in found[1] if m.family != "capsule"), key=lambda m: m.name)
    assert [m.name for m in rest] == sorted(m.name for m in found[0])
    for a, b in zip(rest, sorted(found[0], key=lambda m: m.name)):
        assert abs(a.eigenvalue - b.eigenvalue) <= 1e-9 * max(abs(b.eigenvalue), 1.0)


# ---------------------------------------------------------------------------------
# The harness: the capsule pivots about the confluence
# ---------------------------------------------------------------------------------

#: Three legs from attach points at radius a and height z_a (body z, from the CG) to a
#: confluence of 5 kg; each leg ℓ long.
ATTACH_RADIUS, ATTACH_Z, LEG, CONFLUENCE = 1.0, -1.0, 2.0, 5.0


def harnessed(stiffness):
    points = tuple((ATTACH_RADIUS * math.cos(a), ATTACH_RADIUS * math.sin(a), ATTACH_Z)
                   for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    harness = HarnessParameters(legs=3, leg_length=LEG, leg_stiffness=stiffness,
                                leg_damping=0.0, confluence_mass=CONFLUENCE)
    return prescribed(rigid(points), (canopy(attach=0),), M0 + M1 + CONFLUENCE, harness)


def pivoted():
    """The rigid limit: capsule and confluence one body (parallel axes), pivoting at the
    confluence, the legs' unstretched height −z_a + √(ℓ² − a²) above the capsule's CG."""
    height = -ATTACH_Z + math.sqrt(LEG ** 2 - ATTACH_RADIUS ** 2)
    mass = M0 + CONFLUENCE
    shift = CONFLUENCE * height / mass               # the body's CG toward the pivot
    inertia = I_T + M0 * shift ** 2 + CONFLUENCE * (height - shift) ** 2
    return lagrangian(l=height - shift, m0=mass, inertia=inertia)


def test_stiff_harness_legs_converge_to_the_capsule_pivoting_about_the_confluence():
    """The relative error of the pendulum and the rocking against the pivoted body
    falls as 1/k (the legs' compliance): tenfold per decade of stiffness, and below
    1e-5 and 1e-4 at 1e8 N/m."""
    pendulum, rocking = pivoted()
    errors = []
    for stiffness in (1e6, 1e7, 1e8):
        found = by_name(modes(trim(harnessed(stiffness))))
        assert {"confluence bounce", "confluence sway (North)",
                "confluence sway (East)"} <= set(found)
        errors.append([abs(found["pendulum (North-Down)"].eigenvalue - pendulum) / abs(pendulum),
                       abs(found["capsule pitch rock"].eigenvalue - rocking) / abs(rocking)])
        assert found["capsule roll rock"].eigenvalue == pytest.approx(
            found["capsule pitch rock"].eigenvalue, rel=1e-8)
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    assert np.all((9.0 < ratios) & (ratios < 11.0)), ratios
    assert errors[-1, 0] < 1e-5 and errors[-1, 1] < 1e-4


# ---------------------------------------------------------------------------------
# Margins and the black-box FMU
# ---------------------------------------------------------------------------------

def test_the_margins_loop_closed_has_the_hanging_capsules_swing_and_roll():
    """The loop broken at the canopy's normal force in the East-Down plane (default),
    closed again: the East-Down pendulum and the roll of the Lagrangian reference."""
    loop, _ = loop_transfer_function(hanging(cn_alphadot=0.3))
    closed = [z for z in control.poles(control.feedback(loop, 1)) if z.imag > 0.1]
    for lam in lagrangian(cn_alphadot=0.3):
        assert min(abs(z - lam) for z in closed) <= 1e-6 * abs(lam)


@pytest.mark.parametrize("offset", [0.0, 0.4])
def test_fmu_black_box_linearisation_of_a_rigid_capsule_agrees_with_the_model(
        fmu_factory, offset):
    """Through the FMU's parameters, outputs and get/set state: the swing and the
    capsule's modes of the hanging capsule (and of one hanging pitched by its offset
    attach point) within 1e-4 of the model's linearisation."""
    capsule = rigid(((offset, 0.0, -1.5),))
    params = prescribed(capsule, (canopy(0.3),), M0 + M1).with_values(
        {"solver.max_step": 0.002})
    point = trim(params)
    eigenvalues = np.linalg.eigvals(fmu_state_matrix(fmu_factory(1), params,
                                                     reduced_coordinates(point.state, params)))
    found = modes(point)
    assert {m.family for m in found} == {"swing", "capsule"} and len(found) == 4
    for m in found:
        nearest = eigenvalues[np.argmin(np.abs(eigenvalues - m.eigenvalue))]
        assert abs(nearest - m.eigenvalue) <= 1e-4 * abs(m.eigenvalue), m.name


def test_the_black_box_refuses_a_harness_by_name():
    params = harnessed(1e7)
    with pytest.raises(ValueError, match="harness.legs = 3"):
        reduced_coordinates(trim(params).state, params)


# ---------------------------------------------------------------------------------
# The command line on a rigid-capsule case file
# ---------------------------------------------------------------------------------

CASE = f"""\
[meta]
id = "hanging_capsule"
title = "A rigid capsule hanging 1.5 m below its attach point under one canopy"
[system]
chutes = 1
[capsule]
model = "rigid"
mass = "{M0} kg"
inertia_xx = "{I_T} kg*m^2"
inertia_yy = "{I_T} kg*m^2"
inertia_zz = "{I_A} kg*m^2"
[[capsule.attach]]
x = "0 m"
y = "0 m"
z = "-1.5 m"
[chute]
mass = "{M1} kg"
area = "{S} m^2"
CA = {CA}
CN_alpha = {CN_ALPHA}
CN_alphadot = 0.3
ref_length = "{REF_LENGTH} m"
riser_length = "{L} m"
attach = "point1"
[atmosphere]
model = "constant"
rho0 = "{RHO} kg/m^3"
[aero]
angle = "geometric"
q_fixed = "{steady_q(M0 + M1)} Pa"
[riser]
model = "rigid"
[init]
h = "1000 m"
v_d = "50 m/s"
[run]
stop_time = "10 s"
step = "0.01 s"
"""


def run(capsys, *argv):
    code = main(list(argv))
    return code, capsys.readouterr().out


@pytest.fixture
def case_file(tmp_path):
    path = tmp_path / "hanging_capsule.toml"
    path.write_text(CASE)
    return path


def test_command_line_trims_linearises_and_names_a_rigid_capsules_modes(capsys, case_file,
                                                                        tmp_path):
    code, out = run(capsys, "modes", str(case_file), "--json")
    table = {row["mode"]: row for row in json.loads(out)["table"]}
    assert code == 0 and set(table) == {"capsule pitch rock", "capsule roll rock",
                                        "pendulum (North-Down)", "pendulum (East-Down)"}
    pendulum, rocking = lagrangian(cn_alphadot=0.3)
    assert table["capsule pitch rock"]["omega_n [rad/s]"] == pytest.approx(abs(rocking), rel=1e-6)
    assert table["pendulum (North-Down)"]["omega_n [rad/s]"] == pytest.approx(abs(pendulum),
                                                                              rel=1e-6)
    code, out = run(capsys, "trim", str(case_file))
    assert code == 0 and "capsule hang angle" in out
    target = tmp_path / "lin.npz"
    code, _ = run(capsys, "linearize", str(case_file), "--out", str(target))
    data = np.load(target)
    assert code == 0 and data["A"].shape == (18, 18) and data["B"].shape == (18, 9)
    assert list(data["states"][-6:]) == ["capsule_rot_x", "capsule_rot_y", "capsule_rot_z",
                                         "capsule_p", "capsule_q", "capsule_r"]
    assert list(data["inputs"][-3:]) == ["capsule_moment_ext_x", "capsule_moment_ext_y",
                                         "capsule_moment_ext_z"]


def test_command_line_sweeps_and_margins_of_a_rigid_capsule(capsys, case_file):
    """The geometric pendulum's neutral C_Nα̇ is 0 (it damps the rocking too)."""
    code, out = run(capsys, "sweep", str(case_file), "--values=0:0.3:2", "--json")
    data = json.loads(out)
    assert code == 0 and abs(data["neutral_CN_alphadot"]) < 1e-9
    assert {row["mode"] for row in data["table"]} == {
        "capsule pitch rock", "capsule roll rock", "pendulum (North-Down)",
        "pendulum (East-Down)"}
    code, out = run(capsys, "margins", str(case_file), "--json")
    data = json.loads(out)
    margins = {row["margin"]: row["value"] for row in data["table"]}
    assert code == 0 and margins["phase margin"] > 0.0
    assert margins["delay margin (tolerable aerodynamic lag)"] > 0.0
