"""``aero.alphadot``: what the C_Nα̇ term multiplies, against a two-body closed form
written here, independently of the model (its equations are in
``model/aerodynamics.py`` and ``model/dynamics.py``).

**The system** (issue 24 §4): the issue's cluster of four reefed 35 m ringsails under
an 11 t capsule, merged into one canopy — four times one ringsail's area, mass and
enclosed air; the added air volumes made equal, V_A = V_N = 4 × 925 m³ (the normal
one's), so that the air-mass tensor does not turn with the riser; ℓ_ref = 35 m, one
ringsail's D0 (the merged canopy's own D0 would be 70 m); α_trim = 0 (one canopy on
the vertical: the cluster's 12° cone has no single-canopy counterpart); the full
canopy (the reefing schedule is left out: a trim at t = 0 would be at line stretch).

**The closed form** (derived for this test). A vertical descent at V in still air;
the load m_L on the riser of length L (elastic: stretched by the tension m_L·g),
the canopy m_B above it with the isotropic air mass m_a = ρ·(V_i + V_N) (ρ at the
canopy). Small swing θ, the load's horizontal velocity u, the canopy's
ẋ_c = u + L·θ̇ and ẍ_c = u̇ + L·θ̈. The wind angle of attack is α = θ + ẋ_c/V (the
axis's angle from the vertical plus the flow's), Q = ½ρV²S, K = Q·C_Nα,
D = Q·C_Nα̇·ℓ_ref/(2V). The density grows along the path at ρ̇/ρ = r = γ·V,
γ = −(dρ/dh)/ρ, so the air's momentum m_a·v changes by r·m_a·v besides the
acceleration: its force −m_a·a − r·m_a·v. The trim: the load T = m_L·g, the canopy
Q·C_A = (m_B + m_L)·g − r·m_a·V (the air's weight is carried by the air). Horizontally,
the axial force tilted by θ less the riser's pull leaves (m_B·g − r·m_a·V)·θ, and

    m_L·u̇ = m_L·g·θ,
    (m_B + m_a + μ)·ẍ_c = (m_B·g − r·m_a·V)·θ − K·(θ + ẋ_c/V) − D·θ̇ − r·m_a·ẋ_c

with the C_Nα̇ term −D·θ̇ for the axis rate (θ̇ alone: μ = 0) and −D·(θ̇ + ẍ_c/V) for
the angle of attack's rate α̇ = θ̇ + ẍ_c/V, whose ẍ_c part adds μ = D/V = ρ·S·ℓ_ref·C_Nα̇/4
to the inertia. The swing is the complex pair of the 3×3 matrix of (θ, θ̇, u). It is
the exact linearisation of the model's equations at the trim (the vertical and
horizontal motions decouple there), so the tool's modes agree to the linearisation's
round-off.

The densities of the US 1976 atmosphere are ambiance's (its constants differ from
the model's by up to 4e-6 relative; that bounds the US 1976 comparisons at 1e-5); at
constant density the closed form is the tool's to 1e-11.

The issue's figures: ζ 0.0826 from the tool (axis rate), 0.0825 from the hand model
with the axis rate, 0.067 with the true α̇ — a 24 % difference. The hand model's are
this closed form's without the density's change along the path (r = 0).
"""

import math
from dataclasses import replace

import control
import numpy as np
import pytest
from ambiance import Atmosphere
from fmpy import extract, read_model_description

from parafmu.app.runner import Instance, start_values
from parafmu.identify import TestData, identify
from parafmu.identify.experiments import experiments
from parafmu.identify.least_squares import equation_error
from parafmu.identify.report import alphadot_text, summary_markdown
from parafmu.linearize.margins import loop_transfer_function
from parafmu.linearize.modes import linearize, modes
from parafmu.linearize.trim import TrimError, trim
from parafmu.model.cases import CaseError, load_case
from parafmu.model.choices import AlphaDot
from parafmu.model.outputs import output_names
from parafmu.model.parameters import ParameterError, Parameters
from parafmu.model.simulation import Simulator

G0 = 9.80665
#: The merged canopy: the four 35 m ringsails' area, mass and air (see the module text).
MERGED = """\
[meta]
id = "cluster4_merged"
title = "11 t capsule under the four 35 m ringsails of cluster4 merged into one canopy"
[system]
chutes = 1
[capsule]
mass = "11000 kg"
[chute]
mass = "480 kg"
area = "3848.451 m^2"
ref_length = "35 m"
CA = 0.8
CN_alpha = 0.3
alpha_trim = "0 deg"
CN_alphadot = 0.1
riser_length = "42 m"
riser_stiffness = "800000 N/m"
riser_damping = "12000 N*s/m"
enclosed_volume = "12320 m^3"
added_volume_axial = "3700 m^3"
added_volume_normal = "3700 m^3"
[atmosphere]
model = "us1976"
[aero]
angle = "wind"
alphadot = "{alphadot}"
[riser]
model = "elastic"
[init]
h = "3000 m"
v_d = "60 m/s"
[run]
stop_time = "700 s"
step = "0.05 s"
"""


def merged(tmp_path, alphadot="axis_rate", **values):
    path = tmp_path / "cluster4_merged.toml"
    path.write_text(MERGED.format(alphadot=alphadot), encoding="utf-8")
    return load_case(path).params.with_values(values)


def us1976(h):
    """ρ [kg/m3] and γ = −(dρ/dh)/ρ [1/m] at altitude h, from ambiance."""
    step = 1.0
    rho = float(Atmosphere(h).density[0])
    slope = float(Atmosphere(h + step).density[0] - Atmosphere(h - step).density[0]) / (2 * step)
    return rho, -slope / rho


def two_body_swing(*, m_load, m_canopy, area, ca, cn_alpha, cn_alphadot, ref_length,
                   length, volume, rho, gamma, angle_rate):
    """(ω_n, ζ) of the swing of the closed form in the module text; ``volume`` is
    V_i + V_N [m3], ``length`` the riser's length at the trim [m]."""
    g = G0
    m_air = rho * volume
    weight = (m_load + m_canopy) * g
    # trim: ½ρV²S·C_A = W − γ·V·m_a·V
    speed = math.sqrt(weight / (0.5 * rho * area * ca + gamma * m_air))
    q_area = 0.5 * rho * speed ** 2 * area
    stiffness = q_area * cn_alpha
    damping = q_area * cn_alphadot * ref_length / (2 * speed)
    rate = gamma * speed                                   # ρ̇/ρ
    inertia = m_canopy + m_air + (damping / speed if angle_rate else 0.0)
    # inertia·(g·θ + L·θ̈) = (m_B g − r m_a V − K)·θ − (K L/V + D + r m_a L)·θ̇ − (K/V + r m_a)·u
    theta = (m_canopy * g - rate * m_air * speed - stiffness) / inertia - g
    theta_rate = -(stiffness * length / speed + damping + rate * m_air * length) / inertia
    drift = -(stiffness / speed + rate * m_air) / inertia
    a = np.array([[0.0, 1.0, 0.0],
                  [theta / length, theta_rate / length, drift / length],
                  [g, 0.0, 0.0]])
    (swing,) = [lam for lam in np.linalg.eigvals(a) if lam.imag > 0]
    return abs(swing), -swing.real / abs(swing)


def closed_form(p, angle_rate, density_change=True):
    """:func:`two_body_swing` with the data of the one-canopy system ``p`` (without
    ``density_change``: the US 1976 density at the canopy, its change left out)."""
    chute = p.chutes[0]
    m_load = p.capsule.mass
    length = chute.riser_length
    if p.riser.model == 1:   # elastic: stretched by the load's weight
        length += m_load * G0 / chute.riser_stiffness
    h = p.init.h + length    # the canopy, above the capsule
    if p.atmosphere.model == 0:
        rho, gamma = p.atmosphere.rho0, 0.0
    else:
        assert p.atmosphere.model == 2
        rho, gamma = us1976(h)
        gamma = gamma if density_change else 0.0
    return two_body_swing(m_load=m_load, m_canopy=chute.mass, area=chute.area, ca=chute.CA,
                          cn_alpha=chute.CN_alpha, cn_alphadot=chute.CN_alphadot,
                          ref_length=chute.ref_length, length=length,
                          volume=chute.enclosed_volume + chute.added_volume_normal,
                          rho=rho, gamma=gamma, angle_rate=angle_rate)


def pendulum(p):
    """The tool's swing mode (``parafmu modes``): (ω_n, ζ), both planes alike."""
    found = [m for m in modes(trim(p, "descent"))
             if m.name in ("pendulum (North-Down)", "pendulum (East-Down)")]
    assert len(found) == 2
    assert found[0].omega_n == pytest.approx(found[1].omega_n, rel=1e-9)
    return found[0].omega_n, found[0].zeta


# -- the issue's reproductions ------------------------------------------------------------

def test_the_issues_figures(tmp_path):
    """ζ 0.0826 from the tool (axis rate); 0.0825 by hand with the axis rate and 0.067
    with the true α̇ (the hand model leaving out the density's change along the path);
    the tool's angle_rate gives the true-α̇ figure, and each option is its own closed
    form (with the density's change) to the US 1976 densities' agreement."""
    axis = pendulum(merged(tmp_path, "axis_rate"))
    angle = pendulum(merged(tmp_path, "angle_rate"))
    p = merged(tmp_path)
    assert round(axis[1], 4) == 0.0826
    assert round(closed_form(p, False, density_change=False)[1], 4) == 0.0825
    assert round(closed_form(p, True, density_change=False)[1], 3) == 0.067
    assert round(angle[1], 3) == 0.067
    # ambiance's densities are within 4e-6 of the model's (measured: 3e-7 in ζ)
    for tool, rate in ((axis, False), (angle, True)):
        omega, zeta = closed_form(p, rate)
        assert tool[0] == pytest.approx(omega, rel=1e-5)
        assert tool[1] == pytest.approx(zeta, rel=1e-5)
    # the difference that carries into an identified C_N_alphadot: 23.5 %
    assert axis[1] / angle[1] - 1.0 == pytest.approx(0.235, abs=0.005)


# -- both options against the closed form, exactly --------------------------------------

@pytest.mark.parametrize("riser", ["rigid", "elastic"])
@pytest.mark.parametrize("alphadot", ["axis_rate", "angle_rate"])
def test_swing_against_the_two_body_closed_form(tmp_path, riser, alphadot):
    """Constant density (ρ of the US 1976 at the canopy), both riser models: the tool's
    ω and ζ are the closed form's to the linearisation's round-off (measured: 1e-11
    relative; 1e-9 leaves a margin for another machine's arithmetic)."""
    base = merged(tmp_path, alphadot)
    rho, _ = us1976(3042.0)
    p = base.with_values({"atmosphere.model": "constant", "atmosphere.rho0": rho,
                          "riser.model": riser})
    omega, zeta = pendulum(p)
    omega_ref, zeta_ref = closed_form(p, alphadot == "angle_rate")
    assert omega == pytest.approx(omega_ref, rel=1e-9)
    assert zeta == pytest.approx(zeta_ref, rel=1e-9)


def two_body_matrix(p, angle_rate):
    """The closed form's 3×3 matrix of (θ, θ̇, u) at constant density (as
    :func:`two_body_swing`, the matrix itself), and the trim's descent speed."""
    chute, g = p.chutes[0], G0
    rho, length = p.atmosphere.rho0, chute.riser_length
    m_air = rho * (chute.enclosed_volume + chute.added_volume_normal)
    speed = math.sqrt(p.total_mass * g / (0.5 * rho * chute.area * chute.CA))
    q_area = 0.5 * rho * speed ** 2 * chute.area
    stiffness = q_area * chute.CN_alpha
    damping = q_area * chute.CN_alphadot * chute.ref_length / (2 * speed)
    inertia = chute.mass + m_air + (damping / speed if angle_rate else 0.0)
    return np.array([
        [0.0, 1.0, 0.0],
        [((chute.mass * g - stiffness) / inertia - g) / length,
         -(stiffness * length / speed + damping) / (inertia * length),
         -stiffness / (speed * inertia * length)],
        [g, 0.0, 0.0]]), speed


@pytest.mark.parametrize("alphadot", ["axis_rate", "angle_rate"])
def test_kicked_swing_follows_the_closed_form(tmp_path, alphadot):
    """A run (RK4, rigid risers, constant density) started trimmed and kicked by a
    flyout rate of 0.01 rad/s: θ(t) is the closed form's linear response from
    (θ, θ̇, u) = (0, θ̇0, −m_B·L·θ̇0/(m_L + m_B)) (the bodies' centre of mass at rest
    sideways), to 1e-3 of its amplitude (the swing's 0.014 rad: its nonlinearity,
    θ² = 2e-4, and the steps' error; measured 2.7e-4 and 3.6e-4, and 0.13 between the
    options)."""
    rho, _ = us1976(3042.0)
    base = merged(tmp_path, alphadot, **{"atmosphere.model": "constant",
                                         "atmosphere.rho0": rho, "riser.model": "rigid"})
    a, speed = two_body_matrix(base, alphadot == "angle_rate")
    kick = 0.01
    p = base.with_values({"init.v_d": speed, "init.equilibrium": True,
                          "chute[1].init_flyout_rate": kick, "solver.max_step": 0.01})
    r = Simulator(p).run(40.0, 0.05)
    theta = np.arctan2(r["chute[1].r_n"] - r["capsule.r_n"], r["capsule.r_d"] - r["chute[1].r_d"])
    chute, m_load = p.chutes[0], p.capsule.mass
    x0 = np.array([0.0, kick, -chute.mass * chute.riser_length * kick / (m_load + chute.mass)])
    eigenvalues, vectors = np.linalg.eig(a)
    coefficients = np.linalg.solve(vectors, x0)
    reference = np.real(vectors[0] * coefficients @ np.exp(np.outer(eigenvalues, r["time"])))
    assert np.max(np.abs(theta - reference)) < 1e-3 * np.max(np.abs(reference))


@pytest.mark.parametrize("alphadot", ["axis_rate", "angle_rate"])
def test_canopies_on_one_riser_swing_as_their_merged_canopy(tmp_path, alphadot):
    """Two halves of the merged canopy on one vertical (rigid risers: the riser system
    of N tensions; each half's C_Nα̇ inertia its own): the merged closed form."""
    rho, _ = us1976(3042.0)
    one = merged(tmp_path, alphadot, **{"atmosphere.model": "constant",
                                        "atmosphere.rho0": rho, "riser.model": "rigid"})
    chute = one.chutes[0]
    half = replace(chute, mass=chute.mass / 2, area=chute.area / 2,
                   enclosed_volume=chute.enclosed_volume / 2,
                   added_volume_axial=chute.added_volume_axial / 2,
                   added_volume_normal=chute.added_volume_normal / 2)
    two = replace(one, chutes=(half, half))
    found = [m for m in modes(trim(two, "descent")) if m.name.startswith("pendulum")
             and "#" not in m.name]
    assert len(found) == 2
    omega, zeta = closed_form(one, alphadot == "angle_rate")
    for m in found:
        assert m.omega_n == pytest.approx(omega, rel=1e-9)
        assert m.zeta == pytest.approx(zeta, rel=1e-9)


@pytest.mark.parametrize("alphadot", ["axis_rate", "angle_rate"])
def test_the_margins_loop_closes_on_the_models_swing(tmp_path, alphadot):
    """The margins' loop, broken at the normal force (C_Nα̇ on θ̇, or with angle_rate on
    α̇ = θ̇ − the flow angle's rate: a direct term), closed by unity feedback, has the
    model's swing poles (a canopy without air mass: the loop's input acts through the
    canopy's mass)."""
    p = merged(tmp_path, alphadot, **{
        "atmosphere.model": "constant", "atmosphere.rho0": 0.905, "riser.model": "rigid",
        "chute[1].mass": 15000.0, "chute[1].enclosed_volume": 0.0,
        "chute[1].added_volume_axial": 0.0, "chute[1].added_volume_normal": 0.0})
    loop, _ = loop_transfer_function(p)
    assert (loop.D[0, 0] != 0.0) == (alphadot == "angle_rate")
    (closed,) = [z for z in control.poles(control.feedback(loop, 1)) if z.imag > 0.1]
    full = [z for z in np.linalg.eigvals(linearize(trim(p, "descent")).A) if z.imag > 0.1]
    assert len(full) == 2 and all(abs(z - closed) < 1e-6 * abs(closed) for z in full)


@pytest.mark.parametrize("cn_alphadot", [0.0, 0.3, 1.0])
def test_the_options_differ_by_the_flow_turning_alone(tmp_path, cn_alphadot):
    """Without C_Nα̇ the options are one model, bit for bit; with it, angle_rate
    damps less, as the closed form's added inertia μ = ρ·S·ℓ_ref·C_Nα̇/4 says."""
    values = {"atmosphere.model": "constant", "atmosphere.rho0": 0.905, "riser.model": "rigid",
              "chute[1].CN_alphadot": cn_alphadot}
    axis = merged(tmp_path, "axis_rate", **values)
    angle = merged(tmp_path, "angle_rate", **values)
    a_axis = linearize(trim(axis, "descent")).A
    a_angle = linearize(trim(angle, "descent")).A
    if cn_alphadot == 0.0:
        assert np.array_equal(a_axis, a_angle)
        return
    (_, zeta_axis), (_, zeta_angle) = pendulum(axis), pendulum(angle)
    assert zeta_angle < zeta_axis
    for p, zeta, rate in ((axis, zeta_axis, False), (angle, zeta_angle, True)):
        assert zeta == pytest.approx(closed_form(p, rate)[1], rel=1e-9)


def test_geometric_angle_has_one_rate(tmp_path):
    """With the geometric angle the flow's direction is the vertical, which does not
    turn: both options are one model."""
    values = {"aero.angle": "geometric", "aero.q_fixed": 40.0, "riser.model": "rigid"}
    a = [linearize(trim(merged(tmp_path, option, **values), "descent")).A
         for option in ("axis_rate", "angle_rate")]
    assert np.array_equal(a[0], a[1])


@pytest.mark.parametrize("air", [False, True])
def test_locked_system_drift_against_its_closed_form(tmp_path, air):
    """The fixed system (locked risers) moves as one body: its sideways velocity u
    relative to the air decays by the static normal force alone,
    (m_tot + m_a + μ)·u̇ = −K·u/V (α = u/V; the axis does not turn, the flow does),
    μ = D/V with angle_rate, 0 with axis_rate: a real pole −K/(V·(m_tot + m_a + μ))."""
    volume = 16020.0 if air else 0.0
    values = {"atmosphere.model": "constant", "atmosphere.rho0": 0.905,
              "riser.model": "locked", "chute[1].enclosed_volume": 12320.0 if air else 0.0,
              "chute[1].added_volume_axial": 3700.0 if air else 0.0,
              "chute[1].added_volume_normal": 3700.0 if air else 0.0}
    for option in ("axis_rate", "angle_rate"):
        p = merged(tmp_path, option, **values)
        chute = p.chutes[0]
        rho = p.atmosphere.rho0
        weight = p.total_mass * G0
        speed = math.sqrt(weight / (0.5 * rho * chute.area * chute.CA))
        q_area = 0.5 * rho * speed ** 2 * chute.area
        mu = q_area * chute.CN_alphadot * chute.ref_length / (2 * speed ** 2)
        inertia = p.total_mass + rho * volume + (mu if option == "angle_rate" else 0.0)
        pole = -q_area * chute.CN_alpha / (speed * inertia)
        eigenvalues = np.linalg.eigvals(linearize(trim(p, "descent")).A)
        nearest = eigenvalues[np.argmin(np.abs(eigenvalues - pole))]
        assert nearest.real == pytest.approx(pole, rel=1e-9) and abs(nearest.imag) < 1e-9


def test_a_negative_coefficient_past_the_canopys_inertia_is_singular_and_said_so():
    """angle_rate with C_Nα̇ < 0 lowers the canopy's inertia across its riser by up to
    ρ·S·ℓ_ref·|C_Nα̇|/4: the report's light canopies (148.8 kg, no air mass) lose it all
    below C_Nα̇ = −0.0162; the trim says so. The axis rate has no such limit."""
    values = {"riser.model": "rigid", "chute[1].CN_alphadot": -0.2,
              "chute[2].CN_alphadot": -0.2}
    trim(Parameters().with_values(values), "descent")
    with pytest.raises(TrimError) as info:
        trim(Parameters().with_values({**values, "aero.alphadot": "angle_rate"}), "descent")
    message = str(info.value)
    assert "residual nan" in message
    assert ("chute[1].CN_alphadot = -0.2 takes up to 1832 kg from the canopy's inertia "
            "across its riser, which has 148.8 kg") in message
    assert "C_N_alphadot above -0.0162 keeps it regular" in message
    trim(Parameters().with_values({**values, "aero.alphadot": "angle_rate",
                                   "chute[1].CN_alphadot": -0.015,
                                   "chute[2].CN_alphadot": -0.015}), "descent")


# -- the parameter ------------------------------------------------------------------------

def test_default_is_the_axis_rate():
    assert Parameters().aero.alphadot == AlphaDot.AXIS_RATE == 0
    assert AlphaDot.ANGLE_RATE == 1


@pytest.mark.parametrize("written, value", [('"axis_rate"', 0), ('"angle_rate"', 1), ("0", 0),
                                            ("1", 1)])
def test_loader_reads_both_spellings(tmp_path, written, value):
    path = tmp_path / "c.toml"
    path.write_text(f'[meta]\nid = "c"\n[aero]\nalphadot = {written}\n'
                    '[run]\nstop_time = "1 s"\nstep = "0.1 s"\n', encoding="utf-8")
    assert load_case(path).params.aero.alphadot == value


@pytest.mark.parametrize("written", ['"alpha_rate"', '"angle"', "2", "-1", "true", '"1"'])
def test_loader_refuses_other_values(tmp_path, written):
    path = tmp_path / "c.toml"
    path.write_text(f'[meta]\nid = "c"\n[aero]\nalphadot = {written}\n'
                    '[run]\nstop_time = "1 s"\nstep = "0.1 s"\n', encoding="utf-8")
    with pytest.raises(CaseError) as info:
        load_case(path)
    message = str(info.value)
    assert "[aero] alphadot = " in message
    assert "must be one of axis_rate, angle_rate (or their codes 0..1)" in message


@pytest.mark.parametrize("value", [2, -1, "angle", 1.5])
def test_parameters_refuse_other_values(value):
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({"aero.alphadot": value})
    assert info.value.name == "aero.alphadot"
    assert "one of 0 (axis_rate), 1 (angle_rate)" in str(info.value)


def test_the_fmu_takes_the_option(fmu):
    """The FMU's ``aero.alphadot``, an Integer parameter (from its one declaration):
    each value's run is the model's to the last bit, and the two differ."""
    description = read_model_description(str(fmu))
    (variable,) = [v for v in description.modelVariables if v.name == "aero.alphadot"]
    assert (variable.causality, variable.type, int(variable.start)) == ("parameter", "Integer", 0)
    unzipped = extract(str(fmu))
    runs = []
    for option in (AlphaDot.AXIS_RATE, AlphaDot.ANGLE_RATE):
        p = Parameters().with_values({"aero.alphadot": option, "chute[1].CN_alphadot": 0.5,
                                      "chute[2].CN_alphadot": 0.5,
                                      "chute[1].init_flyout_rate": 0.1})
        inst = Instance(description, unzipped, start_values(p), f"alphadot{int(option)}")
        try:
            outputs = inst.outputs()
            rows = []
            for k in range(40):   # the direct model's grid, as fmpy steps
                inst.slave.doStep(k * 0.01, (k + 1) * 0.01 - k * 0.01)
                rows.append(inst.slave.getReal(outputs))
        finally:
            inst.close()
        table = Simulator(p).run(0.4, 0.01)
        direct = np.array([table[name][1:] for name, _, _ in output_names(2)]).T
        assert np.array_equal(np.array(rows), direct)
        runs.append(direct)
    assert not np.array_equal(runs[0], runs[1])


# -- identification: the estimate belongs to the case's definition --------------------

def swing_test(tmp_path, alphadot):
    """A kicked swing of a heavy canopy without air mass (what equation error models),
    sampled every 0.02 s without noise: its kinematics and the model."""
    p = merged(tmp_path, alphadot, **{
        "atmosphere.model": "constant", "atmosphere.rho0": 0.905, "riser.model": "rigid",
        "chute[1].mass": 15000.0, "chute[1].enclosed_volume": 0.0,
        "chute[1].added_volume_axial": 0.0, "chute[1].added_volume_normal": 0.0,
        "chute[1].CN_alphadot": 0.3, "chute[1].init_flyout_rate": 0.05,
        "init.equilibrium": True, "init.v_d": 9.0})
    r = Simulator(p).run(60.0, 0.02)
    names = [f"capsule.{k}_{c}" for k in "rva" for c in "ned"] + [
        f"chute[1].r_{c}" for c in "ned"]
    return p, TestData(r["time"], {n: r[n] for n in names}, f"{alphadot} swing")


@pytest.mark.parametrize("truth", ["axis_rate", "angle_rate"])
def test_equation_error_estimates_the_cases_own_coefficient(tmp_path, truth):
    """Equation error regresses on the α̇ of the case's definition: it recovers the
    truth (measured within 0.1 %); the other definition's regression does not (12 %
    and 30 % off) and fits worse."""
    p, test = swing_test(tmp_path, truth)
    free = ["chute.CN_alpha", "chute.CN_alphadot"]
    right = equation_error(test, p, free)
    other = "angle_rate" if truth == "axis_rate" else "axis_rate"
    wrong = equation_error(test, p.with_values({"aero.alphadot": other}), free)
    assert right.values["chute.CN_alpha"] == pytest.approx(0.3, rel=0.01)
    assert right.values["chute.CN_alphadot"] == pytest.approx(0.3, rel=0.01)
    assert abs(wrong.values["chute.CN_alphadot"] / 0.3 - 1.0) > 0.05
    assert right.normal_r2 > 0.999 > wrong.normal_r2


@pytest.mark.parametrize("alphadot, says", [
    ("axis_rate", 'aero.alphadot = "axis_rate": C_N_alphadot multiplies the riser axis\'s '
                  "rate, the flow direction held fixed"),
    ("angle_rate", 'aero.alphadot = "angle_rate": C_N_alphadot multiplies the angle of '
                   "attack's rate, the riser axis's rate relative to the flow direction's")])
def test_the_report_says_which_definition_its_coefficient_belongs_to(tmp_path, alphadot,
                                                                    says):
    p, test = swing_test(tmp_path, alphadot)
    case = replace(load_case(tmp_path / "cluster4_merged.toml"), params=p, stop_time=60.0,
                   step=0.02)
    est = identify(test, case, ["chute.CN_alpha", "chute.CN_alphadot"], method="ee")
    assert est.values[1] == pytest.approx(0.3, rel=0.01)
    text = summary_markdown(est, "swing", "ee", 0.1, p)
    model = text[text.index("## Model"):text.index("## Correlation")]
    assert says in model and 'aero.angle = "wind"' in model


def test_geometric_report_names_the_one_rate(tmp_path):
    for option in ("axis_rate", "angle_rate"):
        p = merged(tmp_path, option, **{"aero.angle": "geometric"})
        assert "the rate of the riser's angle from the vertical" in alphadot_text(p)


def test_tests_of_different_definitions_are_not_identified_together(tmp_path):
    p_axis, test = swing_test(tmp_path, "axis_rate")
    case = replace(load_case(tmp_path / "cluster4_merged.toml"), stop_time=60.0, step=0.02)
    axis = replace(case, params=p_axis)
    angle = replace(case, params=p_axis.with_values({"aero.alphadot": 1}))
    with pytest.raises(ValueError, match="differ in aero.alphadot .axis_rate, angle_rate."):
        experiments([test, test], [axis, angle], ["chute.CN_alphadot"])


@pytest.mark.parametrize("alphadot", ["axis_rate", "angle_rate"])
def test_the_margins_loop_closes_on_the_models_swing_with_air_mass(tmp_path, alphadot):
    """As above, the canopy with its enclosed and added air: the loop's input, a force
    across the riser, accelerates the canopy's mass and the air the model holds with
    it across the riser (it divided by the mass alone: closed, the loop gave
    -0.0964+0.4465j where the model's swing is -0.0429+0.5177j)."""
    p = merged(tmp_path, alphadot, **{
        "atmosphere.model": "constant", "atmosphere.rho0": 0.905, "riser.model": "rigid"})
    assert p.chutes[0].added_volume_normal > 0 and p.chutes[0].enclosed_volume > 0
    loop, _ = loop_transfer_function(p)
    closed = [z for z in control.poles(control.feedback(loop, 1)) if z.imag > 0.1]
    full = [z for z in np.linalg.eigvals(linearize(trim(p, "descent")).A) if z.imag > 0.1]
    assert len(full) == 2
    for z in full:
        assert min(abs(z - c) for c in closed) < 1e-6 * abs(z)
