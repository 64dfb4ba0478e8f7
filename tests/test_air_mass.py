"""Enclosed and added air mass against closed forms written here, independently of the
model (its equations are in ``model/air_mass.py``).

* Case 3's updraft with enclosed + axial air: the tanh solution with the inertia
  m + ρ(V_i + V_A) and the weight m·g (the time constant grows, the final speed not).
* Case 6's pendulum with isotropic air (V_A = V_N): ω² = (Q·C_Nα + g·m_a)/((m_B + m_a)·L),
  2ζω = Q·C_Nα̇·D0/(2V∞·(m_B + m_a)·L), m_a = ρ·Σ(V_i + V_N): exact from the
  linearisation, 1 % through the FMU.
* The same pendulum with V_A ≠ V_N: the turning tensor and its couple add the
  stiffness β·V²/L and a coupling to the load's drift (the linear model derived in
  :func:`anisotropic_swing_matrix`).
* Momentum: with no aerodynamic force and no gravity, (m + ρ(h)·V)·v is constant along
  the path, so the density's change with altitude is in the force (exponential and
  US 1976 atmospheres).
* Energy: no aerodynamic force, constant density: the bodies' kinetic and potential
  energy, the risers' elastic energy and the air's ½·vᵀ·M·v are conserved.
* A sheared wind profile: the canopy at rest in the air it descends through is
  carried along by the added mass, a = m_N/(m + m_N)·ẇ.
"""

import math

import fmpy
import numpy as np
import pytest
from ambiance import Atmosphere

from parafmu.linearize.modes import modes
from parafmu.linearize.trim import trim
from parafmu.model.cases import load_case
from parafmu.model.interface import fmu_values
from parafmu.model.parameters import G0, ParameterError, Parameters
from parafmu.model.references.descent import updraft_descent
from parafmu.model.simulation import Simulator

from conftest import CASES, case


def air(params, *, enclosed=0.0, axial=0.0, normal=0.0):
    """``params`` with every canopy carrying these volumes [m3]."""
    values = {}
    for i in range(1, params.n_chutes + 1):
        values.update({f"chute[{i}].enclosed_volume": enclosed,
                       f"chute[{i}].added_volume_axial": axial,
                       f"chute[{i}].added_volume_normal": normal})
    return params.with_values(values)


# -- case 3: the updraft ---------------------------------------------------------------

@pytest.mark.fmu
def test_updraft_response_slows_by_the_enclosed_and_axial_air_through_the_fmu(fmu):
    c = case("case03")
    enclosed, axial = 3000.0, 1500.0
    p = air(c.params, enclosed=enclosed, axial=axial, normal=5000.0)   # normal: unused
    rho = p.atmosphere.rho0
    mass = p.total_mass
    air_mass = p.n_chutes * rho * (enclosed + axial)
    area, ca = sum(ch.reference_area for ch in p.chutes), p.chutes[0].CA
    result = fmpy.simulate_fmu(str(fmu), stop_time=c.stop_time, output_interval=c.step,
                               start_values=fmu_values(p),
                               output=["h", "capsule.v_d", "capsule.vrel_d", "capsule.a_d"])
    t = result["time"]
    assert t[-1] == pytest.approx(c.stop_time)
    updraft = -p.windfield.shear_d
    ref = updraft_descent(t, mass=mass + air_mass, weight=mass * G0, area=area, cz=ca,
                          rho=rho, h0=p.init.h, updraft=updraft)
    rel = lambda a, b: np.max(np.abs(a - b)) / np.max(np.abs(b))
    assert rel(result["capsule.v_d"], ref["v_down"]) < 1e-4
    assert rel(result["capsule.vrel_d"], ref["v_air"]) < 1e-4
    assert rel(result["h"], ref["h"]) < 1e-4
    assert rel(-result["capsule.a_d"], ref["decel"]) < 1e-4
    # the stated time constant (M + rho V_i + rho V_A)/(rho S C_A V), V the final
    # air-relative speed, and the unchanged final speed
    v_term = math.sqrt(2 * mass * G0 / (rho * area * ca))
    tau = (mass + air_mass) / (rho * area * ca * v_term)
    without = updraft_descent(t, mass=mass, weight=mass * G0, area=area, cz=ca, rho=rho,
                              h0=p.init.h, updraft=updraft)
    assert ref["decel0"] == pytest.approx(without["decel0"] * mass / (mass + air_mass))
    assert 1.0 / (2.0 * rho * area * ca / (2.0 * (mass + air_mass)) * v_term) == pytest.approx(tau)
    assert rel(result["capsule.v_d"], without["v_down"]) > 1e-2   # the air mass shows


# -- case 6: the pendulum --------------------------------------------------------------

def isotropic_pendulum(p, m_air):
    """(ω_n, ζ) of the closed form above for case 6's system with air mass m_air [kg]."""
    chute = p.chutes[0]
    q, area, m_b, length = p.aero.q_fixed, 2 * chute.area, 2 * chute.mass, chute.riser_length
    v_inf = math.sqrt(2 * q / p.atmosphere.rho0)
    omega = math.sqrt((q * area * chute.CN_alpha + G0 * m_air) / ((m_b + m_air) * length))
    two_zeta_omega = q * area * chute.CN_alphadot * chute.nominal_diameter / (
        2 * v_inf * (m_b + m_air) * length)
    return omega, two_zeta_omega / (2 * omega)


@pytest.mark.parametrize("name", ["case06a", "case06b"])
def test_pendulum_with_isotropic_air_mass_from_the_linearisation(name):
    enclosed, normal = 2000.0, 800.0
    p = air(case(name).params, enclosed=enclosed, axial=normal, normal=normal)
    m_air = 2 * p.atmosphere.rho0 * (enclosed + normal)
    omega, zeta = isotropic_pendulum(p, m_air)
    pendulum = [m for m in modes(trim(p, "descent")) if m.name.startswith("pendulum")]
    assert len(pendulum) == 2
    for m in pendulum:
        assert m.omega_n == pytest.approx(omega, rel=1e-6)
        assert m.zeta == pytest.approx(zeta, abs=1e-6)
    assert omega < isotropic_pendulum(p, 0.0)[0] * 0.9      # heavier: slower


@pytest.mark.fmu
def test_pendulum_with_isotropic_air_mass_through_the_fmu(fmu):
    c = case("case06b")
    enclosed, normal = 2000.0, 800.0
    p = air(c.params, enclosed=enclosed, axial=normal, normal=normal)
    omega, zeta = isotropic_pendulum(p, 2 * p.atmosphere.rho0 * (enclosed + normal))
    result = fmpy.simulate_fmu(str(fmu), stop_time=20.0, output_interval=c.step,
                               start_values=fmu_values(p),
                               output=["capsule.r_e", "capsule.r_d", "chute[1].r_e",
                                       "chute[1].r_d"])
    t = result["time"]
    theta = np.arctan2(result["chute[1].r_e"] - result["capsule.r_e"],
                       result["capsule.r_d"] - result["chute[1].r_d"])
    rate0 = p.chutes[0].init_flyout_rate
    omega_d = omega * math.sqrt(1 - zeta ** 2)
    ref = rate0 / omega_d * np.exp(-zeta * omega * t) * np.sin(omega_d * t)
    assert np.max(np.abs(theta - ref)) <= 0.01 * np.max(np.abs(ref))


def anisotropic_swing_matrix(p, m_normal, beta, speed):
    """The linear swing of case 6's system in a vertical descent at ``speed`` [m/s]
    relative to the air
    (derived for this test; small θ, rigid riser L, canopies merged: mass m_B, normal
    air mass m_N, β = m_A − m_N summed over them; axial force Q·C_A = the weight)::

        (m_B + m_N)·ẍ_c = m_B·g·θ − Q·(C_Nα·θ + C_Nα̇·D0/(2V∞)·θ̇) − β·V·(u + V·θ)/L
        m_L·u̇ = m_L·g·θ + β·V·(u + L·θ̇ + V·θ)/L,      L·θ̈ = ẍ_c − u̇

    with u the load's horizontal velocity: the air's momentum m_N·v_x − β·V·θ turning
    with the riser and its couple β·(e·v)·(v − (e·v)·e)/L (on the canopy; the load
    takes the opposite). Returns the matrix of (θ, θ̇, u)."""
    chute = p.chutes[0]
    q, area, m_b, length = p.aero.q_fixed, 2 * chute.area, 2 * chute.mass, chute.riser_length
    m_l = p.capsule.mass
    damping = q * area * chute.CN_alphadot * chute.nominal_diameter / (
        2 * math.sqrt(2 * q / p.atmosphere.rho0))
    inertia = m_b + m_normal
    # rows: x_c'' and u' as linear forms in (theta, thetadot, u)
    canopy = np.array([m_b * G0 - q * area * chute.CN_alpha - beta * speed ** 2 / length,
                       -damping, -beta * speed / length]) / inertia
    load = np.array([G0 + beta * speed ** 2 / (m_l * length), beta * speed / m_l,
                     beta * speed / (m_l * length)])
    return np.array([[0.0, 1.0, 0.0], (canopy - load) / length, load])


@pytest.mark.parametrize("axial, normal", [(3000.0, 500.0), (200.0, 2500.0)])
def test_turning_air_mass_tensor_adds_stiffness_and_couples_the_drift(axial, normal):
    base = case("case06b").params.with_values({"init.v_e": 0.0})
    enclosed = 1000.0
    q, chute = base.aero.q_fixed, base.chutes[0]
    # the axial force exactly the weight: the descent is an equilibrium
    ca = base.total_mass * G0 / (q * 2 * chute.area)
    p = air(base.with_values({"chute[1].CA": ca, "chute[2].CA": ca}),
            enclosed=enclosed, axial=axial, normal=normal)
    rho = p.atmosphere.rho0
    m_normal = 2 * rho * (enclosed + normal)
    beta = 2 * rho * (axial - normal)
    t = trim(p, "descent")
    speed = t.outputs()["capsule.v_d"]   # the trim's descent rate (q is fixed, not V)
    assert speed == pytest.approx(p.init.v_d)
    eigenvalues = np.linalg.eigvals(anisotropic_swing_matrix(p, m_normal, beta, speed))
    (swing,) = [e for e in eigenvalues if e.imag > 0]
    pendulum = [m for m in modes(t) if m.name.startswith("pendulum")]
    assert len(pendulum) == 2
    for m in pendulum:
        assert m.omega_n == pytest.approx(abs(swing), rel=1e-5)
        assert m.zeta == pytest.approx(-swing.real / abs(swing), abs=1e-5)
    # what the turning adds: against the isotropic law with the same normal air mass
    iso = np.linalg.eigvals(anisotropic_swing_matrix(p, m_normal, 0.0, speed))
    (iso_swing,) = [e for e in iso if e.imag > 0]
    assert abs(abs(swing) - abs(iso_swing)) > 1e-3 * abs(iso_swing)


# -- the density's change along the path ---------------------------------------------

def ballistic(params, *, enclosed, axial):
    """Gravity and aerodynamics off, the locked system moving down at 200 m/s."""
    p = params.with_values({"environment.gravity": 0.0, "riser.model": "locked",
                            "init.v_d": 200.0, "chute[1].CA": 0.0, "chute[2].CA": 0.0,
                            "chute[1].CN_alpha": 0.0, "chute[2].CN_alpha": 0.0,
                            "solver.max_step": 0.01})
    return air(p, enclosed=enclosed, axial=axial, normal=100.0)


@pytest.mark.parametrize("atmosphere", ["exponential", "us1976"])
def test_momentum_of_bodies_and_air_is_conserved_as_the_density_changes(atmosphere):
    enclosed, axial = 20000.0, 10000.0
    p = ballistic(Parameters().with_values({"atmosphere.model": atmosphere,
                                            "init.h": 30000.0}),
                  enclosed=enclosed, axial=axial)
    r = Simulator(p).run(100.0, 0.01)
    h_canopy = -r["chute[1].r_d"]
    if atmosphere == "us1976":
        rho = Atmosphere(h_canopy).density
    else:
        rho = p.atmosphere.A * np.exp(-p.atmosphere.B * h_canopy)
    mass = p.total_mass
    volume = p.n_chutes * (enclosed + axial)
    momentum = (mass + rho * volume) * r["capsule.v_d"]
    assert h_canopy[0] - h_canopy[-1] > 10000.0           # through a 4-fold density change
    assert rho[-1] / rho[0] > 4.0
    # ambiance's US 1976 densities differ from the model's by up to 4e-6 (its constants):
    # that, times the air's share of the inertia (< 0.6), bounds the US 1976 check
    tolerance = 2.5e-6 if atmosphere == "us1976" else 1e-9
    assert np.max(np.abs(momentum / momentum[0] - 1.0)) < tolerance
    assert r["capsule.v_d"][-1] < 0.6 * 200.0             # the air slows it down


# -- energy ------------------------------------------------------------------------------

def energy(r, p):
    """Kinetic + potential energy of the bodies, elastic energy of the risers and the
    air's kinetic energy ½·vᵀ·M·v (still air, constant density) [J], per sample."""
    g, rho = p.environment.gravity, p.atmosphere.rho0
    total = 0.5 * p.capsule.mass * sum(r[f"capsule.v_{k}"] ** 2 for k in "ned")
    total -= p.capsule.mass * g * r["capsule.r_d"]
    for i, chute in enumerate(p.chutes, start=1):
        v = np.stack([r[f"chute[{i}].v_{k}"] for k in "ned"])
        d = np.stack([r[f"chute[{i}].r_{k}"] - r[f"capsule.r_{k}"] for k in "ned"])
        length = np.linalg.norm(d, axis=0)
        e = d / length
        along = np.sum(e * v, axis=0)
        m_axial = rho * (chute.enclosed_volume + chute.added_volume_axial)
        m_normal = rho * (chute.enclosed_volume + chute.added_volume_normal)
        total += 0.5 * chute.mass * np.sum(v * v, axis=0) - chute.mass * g * r[f"chute[{i}].r_d"]
        total += 0.5 * (m_normal * np.sum(v * v, axis=0) + (m_axial - m_normal) * along ** 2)
        if p.riser.model == 1:   # elastic
            stretch = np.maximum(length - chute.riser_length, 0.0)
            total += 0.5 * chute.riser_stiffness * stretch ** 2
    return total


@pytest.mark.parametrize("riser", ["elastic", "rigid"])
def test_energy_of_bodies_risers_and_air_is_conserved(riser):
    p = Parameters().with_values({
        "environment.gravity": 3.71, "riser.model": riser, "atmosphere.model": "constant",
        "init.h": 30000.0, "init.v_d": 20.0, "init.v_e": 5.0, "solver.max_step": 1e-3,
        "init.equilibrium": True,
        **{f"chute[{i}].{k}": 0.0 for i in (1, 2) for k in ("CA", "CN_alpha", "riser_damping")},
        # soft risers, stretched by the lag of the canopies' air (it has no weight):
        # a riser that snaps taut from slack is an impact RK4 resolves only to its
        # step's order, as without air mass
        **{f"chute[{i}].riser_stiffness": 1000.0 for i in (1, 2)},
        "chute[1].init_flyout": 0.3, "chute[2].init_flyout": 0.2,
        "chute[2].init_azimuth": 2.0, "chute[1].init_flyout_rate": 0.03,
        "chute[2].init_azimuth_rate": 0.03,
        "chute[1].enclosed_volume": 300.0, "chute[1].added_volume_axial": 900.0,
        "chute[1].added_volume_normal": 100.0, "chute[2].added_volume_axial": 50.0,
        "chute[2].added_volume_normal": 700.0})
    r = Simulator(p).run(60.0, 0.01)
    e = energy(r, p)
    # the energy exchanged between its forms (the capsule's potential energy alone
    # changes by this much): the scale of the tolerance
    exchanged = np.ptp(-p.capsule.mass * p.environment.gravity * r["capsule.r_d"])
    assert exchanged > 1e8
    assert min(np.ptp(r[f"chute[{i}].flyout"]) for i in (1, 2)) > 0.1   # they swing
    assert np.max(np.abs(e - e[0])) <= 1e-9 * exchanged


# -- the air's acceleration ------------------------------------------------------------

def test_sheared_profile_carries_the_canopy_by_its_added_mass():
    """Gravity and aerodynamics off: the system descends at V through a wind growing
    East by k per metre of height; the air it meets accelerates at −k·V, and the
    locked system follows at m_N/(m + m_N) of that (the axis stays vertical)."""
    speed, k, h0 = 50.0, 0.01, 3000.0
    rows = ((0.0, 0.0, 0.0, 0.0), (6000.0, 0.0, 60.0, 0.0))
    p = Parameters().with_values({
        "environment.gravity": 0.0, "riser.model": "locked", "atmosphere.model": "constant",
        "init.h": h0, "init.v_d": speed, "windfield.profile": rows, "solver.max_step": 0.01,
        **{f"chute[{i}].{key}": 0.0 for i in (1, 2) for key in ("CA", "CN_alpha")},
        **{f"chute[{i}].added_volume_normal": 4000.0 for i in (1, 2)},
        **{f"chute[{i}].added_volume_axial": 9000.0 for i in (1, 2)},
        **{f"chute[{i}].enclosed_volume": 1000.0 for i in (1, 2)}})
    # at rest in the air at the canopies' height
    h_canopy = h0 + p.chutes[0].riser_length
    p = p.with_values({"init.v_e": k * h_canopy})
    r = Simulator(p).run(20.0, 0.01)
    m_normal = 2 * p.atmosphere.rho0 * (1000.0 + 4000.0)
    accel = m_normal / (p.total_mass + m_normal) * (-k * speed)
    expected = k * h_canopy + accel * r["time"]
    assert np.max(np.abs(r["capsule.v_e"] - expected)) < 1e-9 * abs(accel * 20.0)
    assert np.max(np.abs(r["capsule.v_d"] - speed)) < 1e-9


# -- the parameters --------------------------------------------------------------------

def test_air_volumes_default_to_none_and_refuse_negative_values(tmp_path):
    chute = Parameters().chutes[0]
    assert (chute.enclosed_volume, chute.added_volume_axial, chute.added_volume_normal) == (0, 0, 0)
    with pytest.raises(ParameterError, match=r"chute\[1\]\.added_volume_normal.*0"):
        Parameters().with_values({"chute[1].added_volume_normal": -1.0})
    text = (CASES / "case01_constant_density.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[chute]", '[chute]\nenclosed_volume = "-5 ft**3"', 1))
    with pytest.raises(Exception, match="enclosed_volume"):
        load_case(bad)


# -- the air mass of an opening canopy -------------------------------------------------

def opening(*, ca, n, fill_time=2.0, enclosed=3000.0, axial=1500.0, v0=80.0):
    """Gravity off, the locked system at v0 down, both canopies inflating from zero
    at t = 0 (area ratio σ = (t/t_fill)^n, volumes ∝ σ^{3/2})."""
    return Parameters().with_values({
        "environment.gravity": 0.0, "riser.model": "locked", "atmosphere.model": "constant",
        "init.h": 20000.0, "init.v_d": v0, "solver.max_step": fill_time / 2000,
        **{f"chute[{i}].{k}": v for i in (1, 2) for k, v in (
            ("CA", ca), ("CN_alpha", 0.0), ("fill_start", 0.0), ("fill_time", fill_time),
            ("fill_exponent", n), ("enclosed_volume", enclosed),
            ("added_volume_axial", axial), ("added_volume_normal", 10.0))}})


# n >= 2: the air mass ∝ t^{3n/2} starts smoothly (with n = 1 its rate ∝ √t, which
# RK4 resolves only to h^1.5 in the first step after line stretch)
@pytest.mark.parametrize("n", [2.0, 3.0])
def test_opening_canopy_gives_momentum_to_the_air_it_takes_in(n):
    """No drag: (m + ρ·V·σ(t)^{3/2})·v = m·v0, the air mass growing from nothing."""
    p = opening(ca=0.0, n=n)
    r = Simulator(p).run(3.0, 0.001)
    sigma = np.minimum(r["time"] / 2.0, 1.0) ** n
    air_mass = p.atmosphere.rho0 * 2 * (3000.0 + 1500.0) * sigma ** 1.5
    expected = p.total_mass * 80.0 / (p.total_mass + air_mass)
    assert np.max(np.abs(r["capsule.v_d"] - expected)) < 1e-9 * 80.0
    assert expected[-1] < 0.8 * 80.0      # the air mass shows


@pytest.mark.parametrize("n", [2.0, 3.0])
def test_opening_load_with_the_air_mass_against_the_reduced_equation(n):
    """With drag: d/dt[(m + ρ·V·σ^{3/2})·v] = −½·ρ·v²·C_A·S0·σ, the one-body equation
    integrated here at rtol 1e-12; the speed and the deceleration to 1e-8."""
    from scipy.integrate import solve_ivp
    ca, fill = 0.85, 2.0
    p = opening(ca=ca, n=n, fill_time=fill)
    rho, mass = p.atmosphere.rho0, p.total_mass
    volume = 2 * (3000.0 + 1500.0)
    cs = ca * sum(c.reference_area for c in p.chutes)

    def rate(t, y):
        sigma = min(t / fill, 1.0) ** n
        dsigma = n / fill * (t / fill) ** (n - 1.0) if t < fill else 0.0
        inertia = mass + rho * volume * sigma ** 1.5
        inertia_rate = rho * volume * 1.5 * sigma ** 0.5 * dsigma
        return [(-0.5 * rho * y[0] ** 2 * cs * sigma - inertia_rate * y[0]) / inertia]

    r = Simulator(p).run(4.0, 0.001)
    t = r["time"]
    ref = solve_ivp(rate, (0.0, 4.0), [80.0], t_eval=t, rtol=1e-12, atol=1e-12,
                    method="DOP853", first_step=1e-6, max_step=fill / 200)
    assert np.max(np.abs(r["capsule.v_d"] - ref.y[0])) < 1e-8 * 80.0
    decel = -np.array([rate(tk, [vk])[0] for tk, vk in zip(t, ref.y[0])])
    assert np.max(np.abs(-r["capsule.a_d"] - decel)) < 1e-8 * decel.max()
