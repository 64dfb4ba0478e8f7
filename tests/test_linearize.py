"""Trim, linearisation and modes against closed forms and independent references."""

import math

import numpy as np
import pytest

from parafmu.linearize.modes import linearize, modes
from parafmu.linearize.trim import TrimError, trim
from parafmu.model.parameters import G0
from parafmu.model.references import swing

from conftest import case


def named(found, prefix):
    return [m for m in found if m.name.startswith(prefix)]


@pytest.mark.parametrize("name, zeta", [("case06a", 0.0), ("case06b", 0.8043), ("case06c", -0.4233)])
def test_pendulum_mode_matches_the_closed_form(name, zeta):
    p = case(name).params
    chute = p.chutes[0]
    q, area, m_b = p.aero.q_fixed, 2 * chute.area, 2 * chute.mass
    omega = math.sqrt(q * area * chute.CN_alpha / (m_b * chute.riser_length))
    v_inf = math.sqrt(2 * q / p.atmosphere.rho0)
    two_zeta_omega = q * area * chute.CN_alphadot * chute.nominal_diameter / (2 * v_inf * m_b * chute.riser_length)
    pendulum = named(modes(trim(p, "descent")), "pendulum")
    assert len(pendulum) == 2   # North-Down and East-Down, the canopies swinging together
    for m in pendulum:
        assert m.omega_n == pytest.approx(omega, rel=1e-6)
        assert m.zeta == pytest.approx(two_zeta_omega / (2 * omega), abs=1e-6)
        assert m.zeta == pytest.approx(zeta, abs=5e-5)
    assert omega == pytest.approx(2.654, abs=5e-4)


def test_flyout_trim_and_scissors_mode_match_the_reduced_equations():
    p = case("case07").params
    chute = p.chutes[0]
    eq = swing.flyout_equilibrium(mass_load=p.capsule.mass, mass_canopy=chute.mass,
                                  riser_length=chute.riser_length, q_inf=p.aero.q_fixed,
                                  area=chute.area, CA=chute.CA, CN_alpha=chute.CN_alpha,
                                  alpha_trim=chute.alpha_trim)
    t = trim(p, "flyout")
    y = t.outputs()
    assert y["chute[1].flyout"] == pytest.approx(eq["phi_eq"], abs=1e-9)
    assert y["chute[2].flyout"] == pytest.approx(eq["phi_eq"], abs=1e-9)
    (scissors,) = named(modes(t), "scissors")
    assert scissors.omega_n == pytest.approx(eq["omega_n"], rel=1e-4)
    assert scissors.omega_n == pytest.approx(1.3163, rel=0.01)   # stated, within 1 %
    assert abs(scissors.zeta) < 1e-6


def test_maypole_trim_recovers_the_orbit():
    c = case("case08")
    t = trim(c.params, "maypole")
    y = t.outputs()
    assert math.degrees(t.rate) == pytest.approx(5.0)
    assert y["chute[1].flyout"] == pytest.approx(math.asin(40 / 150), abs=1e-6)
    names = {m.name for m in modes(t)}
    assert "scissors" in names and any(n.startswith("pendulum") for n in names)


@pytest.mark.parametrize("chutes", [1, 2, 3])
def test_vertical_descent_trim_for_any_number_of_parachutes(chutes):
    from parafmu.model.parameters import ChuteParameters, Parameters
    p = Parameters(chutes=(ChuteParameters(),) * chutes).with_values(
        {"init.v_d": 9.0, "riser.model": "elastic"})
    t = trim(p, "descent")
    weight = p.total_mass * G0
    area = sum(c.area for c in p.chutes)
    speed = math.sqrt(2 * weight / (p.atmosphere.rho0 * area * 0.85))
    assert t.state[5] == pytest.approx(speed, rel=1e-9)
    stretch = (weight * p.chutes[0].area / area - p.chutes[0].mass * G0) / p.chutes[0].riser_stiffness
    rise = t.state[0 + 2] - t.state[6 + 2]
    assert rise == pytest.approx(p.chutes[0].riser_length + stretch, rel=1e-9)
    found = modes(t)
    assert named(found, "riser stretch") and named(found, "heave")
    swings = [m for m in named(found, "pendulum") if math.isfinite(m.damped_period)]
    assert len(swings) == 2 and {m.name for m in swings} == {"pendulum (North-Down)",
                                                             "pendulum (East-Down)"}
    table = t.table()
    assert table.loc[0, "report unit"] == "ft/s"


def test_glide_trim_flies_the_trim_angle_and_shows_the_coning_divergence():
    p = case("case04").params.with_values({"riser.model": "rigid"})
    t = trim(p, "glide")
    assert math.atan2(t.state[4], t.state[5]) == pytest.approx(math.radians(5.0), abs=1e-9)
    unstable = [m for m in modes(t) if m.eigenvalue.real > 1e-6]
    # the out-of-plane divergence noted in case 4, at about sqrt(g/L)
    assert len(unstable) == 1
    assert unstable[0].eigenvalue.real == pytest.approx(math.sqrt(G0 / 45.72), rel=0.01)


def test_light_canopy_physical_pendulum_limit():
    from parafmu.model.parameters import Parameters
    base = Parameters()
    canopy = 1e-3 * base.capsule.mass / 2
    chute = dict(mass=canopy, CA=0.85, CN_alpha=0.85, CN_alphadot=0.0, riser_length=45.72)
    p = base.with_values({"riser.model": "rigid", "aero.angle": "wind", "init.v_d": 10.0,
                          **{f"chute[{i}].{k}": v for i in (1, 2) for k, v in chute.items()}})
    t = trim(p, "descent")
    speed = t.state[5]
    pendulum = [m for m in named(modes(t), "pendulum") if math.isfinite(m.damped_period)]
    assert len(pendulum) == 2
    for m in pendulum:
        assert m.omega_n == pytest.approx(math.sqrt(G0 / 45.72), rel=2e-3)
        assert m.zeta == pytest.approx(speed / (2 * math.sqrt(G0 * 45.72)), rel=2e-3)


def test_linear_model_has_named_signals():
    t = trim(case("case07").params, "flyout")
    sys = linearize(t)
    assert sys.nstates == 18 and sys.ninputs == 3
    assert sys.state_labels[0] == "capsule_r_n" and sys.input_labels == ["wind_n", "wind_e", "wind_d"]
    assert "chute[1]_flyout" in sys.output_labels


def test_trim_failure_is_reported():
    p = case("case01").params.with_values({"chute[1].CA": 0.0, "chute[2].CA": 0.0})
    with pytest.raises(TrimError, match="descent trim not found: residual"):
        trim(p, "descent")    # no drag: no terminal descent
    with pytest.raises(ValueError, match="kind = 'spin'"):
        trim(p, "spin")


def test_neutral_cn_alphadot_is_zero_for_the_geometric_model():
    from parafmu.linearize.sweep import neutral_cn_alphadot
    assert abs(neutral_cn_alphadot(case("case06a").params)) < 1e-9


def test_neutral_cn_alphadot_is_found_beside_an_undamped_yaw():
    """Case 7's cone (geometric model) keeps a yaw neutral at 0 for every C_N_alphadot
    (nothing resists the cluster's turning): it does not cross, and the refinement
    finds the swing's crossing, 0 for the geometric model, from a design of 0.25."""
    from parafmu.linearize.sweep import find_neutral
    p = case("case07").params.with_values({"chute[1].CN_alphadot": 0.25,
                                           "chute[2].CN_alphadot": 0.25})
    neutral = find_neutral(p, "flyout")
    assert abs(neutral.value) < 1e-9 and neutral.unstable_side == "below"
    assert "yaw" not in neutral.mode and neutral.mode


def test_neutral_cn_alphadot_of_the_physical_model():
    """Negative, near -2 C_N_alpha L / D0, where the canopy weathercock mode is neutral."""
    from parafmu.linearize.sweep import _with_cn_alphadot, least_damped_swing, neutral_cn_alphadot
    p = case("case01").params.with_values({"riser.model": "rigid"})
    value = neutral_cn_alphadot(p)
    chute = p.chutes[0]
    estimate = -2 * chute.CN_alpha * chute.riser_length / chute.nominal_diameter
    assert value == pytest.approx(estimate, rel=0.05) and value < 0
    at = least_damped_swing(_with_cn_alphadot(p, value))
    assert abs(at.zeta) < 1e-8
    assert least_damped_swing(_with_cn_alphadot(p, value + 0.05)).zeta > 0
    assert least_damped_swing(_with_cn_alphadot(p, value - 0.05)).zeta < 0


def test_sweep_table_and_figure(tmp_path):
    from parafmu.linearize.sweep import sweep, sweep_figure
    p = case("case06a").params
    table = sweep(p, [-0.16, 0.0, 0.304])
    pendulum = table[table["mode"] == "pendulum (East-Down)"]
    assert pendulum["zeta"].round(3).tolist() == [-0.423, 0.0, 0.804]
    path = sweep_figure(table, tmp_path / "sweep.png")
    assert path.stat().st_size > 10_000


def test_margins_of_the_damped_geometric_pendulum_match_the_closed_form():
    """L(s) = b (C_Na + C_Nad c s)/s^2 with b C_Na = w^2 and b C_Nad c = 2 zeta w:
    |L(j wc)| = 1 at wc^4 = w^4 + (2 zeta w wc)^2, PM = atan(2 zeta w wc / w^2)."""
    from parafmu.linearize.margins import delayed_loop_poles, margins
    p = case("case06b").params
    m = margins(p)
    chute = p.chutes[0]
    q, area, m_b = p.aero.q_fixed, 2 * chute.area, 2 * chute.mass
    w2 = q * area * chute.CN_alpha / (m_b * chute.riser_length)
    v_inf = math.sqrt(2 * q / p.atmosphere.rho0)
    two_zw = q * area * chute.CN_alphadot * chute.nominal_diameter / (2 * v_inf * m_b * chute.riser_length)
    wc = math.sqrt((two_zw**2 + math.sqrt(two_zw**4 + 4 * w2**2)) / 2)
    pm = math.degrees(math.atan2(two_zw * wc, w2))
    assert m.crossover == pytest.approx(wc, rel=1e-6)
    assert m.phase_margin == pytest.approx(pm, rel=1e-6)
    assert m.delay_margin == pytest.approx(math.radians(pm) / wc, rel=1e-6)
    # the loop itself has no gain margin (|L| never 1 where its phase is -180 deg); the
    # reported gain margin is the full model's (its scissors mode), checked in
    # test_modes_clusters against a bisection on the eigenvalues
    import control
    assert control.stability_margins(control.frd(m.loop, np.logspace(-3, 3, 4001)))[0] == math.inf
    # with exactly that aerodynamic lag the loop oscillates neutrally at the crossover
    poles = delayed_loop_poles(m.loop, m.delay_margin)
    nearest = poles[np.argmin(np.abs(poles - 1j * wc))]
    assert abs(nearest.real) < 1e-6 and nearest.imag == pytest.approx(wc, rel=1e-6)
    # a little more lag and it grows, a little less and it decays
    assert np.max(delayed_loop_poles(m.loop, 1.05 * m.delay_margin).real) > 1e-3
    assert abs(m.cn_alphadot_limit) < 1e-9


def test_gain_margin_agrees_with_the_stiffness_parameter_margin():
    """Physical model: the loop's gain margin (frequency domain) is the factor by which
    C_N_alpha may shrink before a swing mode goes unstable (eigenvalues)."""
    from parafmu.linearize.margins import margins
    p = case("case01").params.with_values({"riser.model": "rigid"})
    m = margins(p)
    assert m.gain_margin == pytest.approx(m.cn_alpha_limit / p.chutes[0].CN_alpha, rel=1e-3)
    assert m.phase_margin > 0 and m.delay_margin > 0


@pytest.mark.parametrize("name, kind, extra", [
    ("case06b", "descent", {}), ("case07", "flyout", {}),
    ("case01", "descent", {"riser.model": "rigid"}),
    ("case06b", "descent", {f"chute[{i}].{k}": v for i in (1, 2) for k, v in (
        ("enclosed_volume", 2000.0), ("added_volume_axial", 3000.0),
        ("added_volume_normal", 600.0))})])
def test_fmu_black_box_linearisation_agrees_with_the_model(fmu, name, kind, extra):
    """Swing-mode eigenvalues of the FMU (finite differences through its parameters,
    outputs and get/set state) match the model's linearisation within 1e-4."""
    from parafmu.linearize.blackbox import fmu_state_matrix, reduced_coordinates
    p = case(name).params.with_values(extra)
    t = trim(p, kind)
    eigenvalues = np.linalg.eigvals(fmu_state_matrix(fmu, p, reduced_coordinates(t.state, p)))
    swing = [m for m in modes(t) if m.name.startswith(("pendulum", "scissors", "yaw"))]
    assert len(swing) >= 3
    for m in swing:
        nearest = eigenvalues[np.argmin(np.abs(eigenvalues - m.eigenvalue))]
        # relative, and to 1e-10 for a neutral pole (case 7's undamped yaw, at 0)
        assert abs(nearest - m.eigenvalue) <= 1e-4 * max(abs(m.eigenvalue), 1e-6), m.name


@pytest.mark.parametrize("chutes", [1, 3])
@pytest.mark.parametrize("name, kind", [("case04", "glide"), ("case07", "flyout"),
                                        ("case08", "maypole")])
def test_trims_for_one_and_three_parachutes(name, kind, chutes):
    import dataclasses
    c = case(name)
    spread = tuple(dataclasses.replace(c.params.chutes[0], init_azimuth=2 * math.pi * i / chutes)
                   for i in range(chutes))
    p = dataclasses.replace(c.params, chutes=spread).with_values({"riser.model": "rigid"})
    t = trim(p, kind)
    y = t.outputs()
    flyouts = [y[f"chute[{i}].flyout"] for i in range(1, chutes + 1)]
    assert t.residual < 1e-8
    assert np.ptp(flyouts) < 1e-9                       # the cluster stays symmetric
    if kind == "glide":
        assert math.atan2(t.state[4], t.state[5]) == pytest.approx(math.radians(5), abs=1e-9)
    if kind == "flyout" and chutes == 1:
        # alone, the canopy's normal force must vanish: it flies at its trim angle
        assert flyouts[0] == pytest.approx(p.chutes[0].alpha_trim, abs=1e-9)
    assert modes(t)
