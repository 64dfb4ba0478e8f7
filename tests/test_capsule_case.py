"""Case 14 (cases/case14_rigid_capsule_harness.toml): a rigid crew module on a 3-leg
harness under three mains, against the independent steady-descent reference
(tests/harness_references.py): its start, its end, the figures it states for
``parafmu verify`` and the report's capsule figure."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import capsule_references as ref
from harness_references import (harness_steady_descent, quasi_steady_altitude,
                                quasi_steady_descent)
from parafmu.app.capsule_figure import capsule_figure
from parafmu.app.figures import body_to_ned, figure
from parafmu.app.run_plot import _panels
from parafmu.app.verify import verify, verify_case
from parafmu.model.simulation import Simulator
from parafmu.model.units import convert

from conftest import CASES, case

#: how closely the model's steady state meets the closed form (relative): the runs
#: give 2e-7 to 5e-7 (the descent is quasi-steady, not steady: what is left of the
#: deceleration's change and of the gust's swing)
CLOSE = 5e-6


def system(c) -> dict:
    """The reference's description of case ``c``'s system, read off its parameters."""
    p = c.params
    chute, h, capsule = p.chutes[0], p.harness, p.capsule
    points = np.array(capsule.attach[:h.legs])
    assert all(ch == dataclasses.replace(chute, init_azimuth=ch.init_azimuth,
                                         init_flyout_rate=ch.init_flyout_rate)
               for ch in p.chutes), "the reference is of equal canopies"
    radii = np.hypot(points[:, 0], points[:, 1])
    assert np.allclose(radii, radii[0], rtol=1e-6) and np.allclose(points[:, 2], points[0, 2])
    row0 = capsule.aero_table[0]
    assert row0[0] == 0.0
    return dict(m0=capsule.mass, S_c=capsule.aero_ref_area, CA_c=row0[1],
                m_c=h.confluence_mass, legs=h.legs, radius=float(radii[0]),
                z_attach=float(-points[0, 2]), leg_length=h.leg_length,
                leg_stiffness=h.leg_stiffness, canopies=p.n_chutes, m_p=chute.mass,
                S=chute.reference_area, CA=chute.CA, CN_alpha=chute.CN_alpha,
                alpha_trim=chute.alpha_trim, riser_length=chute.riser_length,
                riser_stiffness=chute.riser_stiffness, g=p.environment.gravity)


@pytest.fixture(scope="module")
def run():
    """Case 14 run with the direct simulator (the FMU's run is the same to round-off:
    tests/test_descent_cases.py; the FMU's own is in the verify test below)."""
    c = case("case14")
    return c, Simulator(c.params).run(c.stop_time, c.step)


def closed_form_at_end(c, result) -> dict:
    return quasi_steady_descent(float(result["h"][-1]), **system(c))


def test_the_end_is_the_closed_form_steady_state(run):
    c, r = run
    cf = closed_form_at_end(c, r)
    assert r["capsule.v_d"][-1] == pytest.approx(cf["V"], rel=CLOSE)
    assert r["capsule.a_d"][-1] == pytest.approx(cf["a_d"], rel=1e-2)
    assert r["capsule.drag"][-1] == pytest.approx(cf["drag"], rel=CLOSE)
    for k in (1, 2, 3):
        assert r[f"harness.leg[{k}].tension"][-1] == pytest.approx(cf["leg_tension"], rel=CLOSE)
    for i in (1, 2, 3):
        assert r[f"chute[{i}].tension"][-1] == pytest.approx(cf["riser_tension"], rel=CLOSE)
        assert r[f"chute[{i}].alpha"][-1] == pytest.approx(cf["phi"], rel=CLOSE)
        assert r[f"chute[{i}].q"][-1] == pytest.approx(cf["q_canopy"], rel=CLOSE)
    assert figure("legs_vertical_end", r, c.params)[0] == pytest.approx(cf["legs_vertical"], rel=CLOSE)
    assert figure("risers_vertical_end", r, c.params)[0] == pytest.approx(
        cf["risers_vertical"], rel=CLOSE)
    assert r["capsule.tilt"][-1] < 1e-5                 # hangs level: 2 arc seconds
    # the canopies sit where the reference puts them, above the capsule
    assert -r["chute[1].r_d"][-1] - r["h"][-1] == pytest.approx(cf["h_canopy"] - r["h"][-1],
                                                                abs=1e-3)


def test_the_descent_loses_the_height_of_the_quasi_steady_rate(run):
    """The kick and the gust cost 0.07 m of the 1,473 m descended in 175 s."""
    c, r = run
    s = system(c)
    h_end = quasi_steady_altitude(c.stop_time, c.params.init.h,
                                  lambda h: harness_steady_descent(h, **s)["V"])
    assert r["h"][-1] == pytest.approx(h_end, abs=0.2)


def test_the_stated_figures_are_the_closed_forms():
    """The case file's [expected] values are the reference at the altitude a quasi-steady
    descent reaches at the stop time, to the digits written (their tolerance): computed
    here without any run."""
    c = case("case14")
    s = system(c)
    h_end = quasi_steady_altitude(c.stop_time, c.params.init.h,
                                  lambda h: harness_steady_descent(h, **s)["V"])
    cf = quasi_steady_descent(h_end, **s)
    closed = {"v_down_end": (cf["V"], "m/s"), "capsule_drag_end": (cf["drag"], "N"),
              "legs_vertical_end": (cf["legs_vertical"], "N"),
              "risers_vertical_end": (cf["risers_vertical"], "N"),
              "leg_tension_end": (cf["leg_tension"], "N"),
              "leg_tension_spread_end": (0.0, "N"), "hang_angle_end": (0.0, "rad"),
              "canopy_alpha_end": (cf["phi"], "rad")}
    assert {e.figure for e in c.expected} == set(closed)
    for e in c.expected:
        value, unit = closed[e.figure]
        assert convert(value, unit, e.unit) == pytest.approx(e.value, abs=e.tolerance), e.name
    # and the start is the closed-form rate at 5,000 ft, to the digits written
    assert c.params.init.v_d == pytest.approx(harness_steady_descent(c.params.init.h, **s)["V"],
                                              abs=0.005 * 0.3048)


def test_the_equilibrium_start_carries_the_closed_form_loads():
    """Without the kick, at t = 0: the solved confluence, cone and hang attitude carry
    the closed-form loads. The start's 28.64 ft/s is not quite the terminal rate, so the
    system decelerates as one body at a_d: the steady state of gravity g' = g − a_d, the
    g' at which the reference's rate is the start's."""
    c = case("case14")
    p = c.params
    s = system(c)
    g = s.pop("g")
    gravity = brentq(lambda g1: harness_steady_descent(p.init.h, g=g1, **s)["V"] - p.init.v_d,
                     0.9 * g, 1.1 * g, xtol=1e-15)
    steady = harness_steady_descent(p.init.h, g=gravity, **s)
    chutes = tuple(dataclasses.replace(ch, init_flyout_rate=0.0) for ch in p.chutes)
    sim = Simulator(dataclasses.replace(p, chutes=chutes))
    y = dict(zip(sim.names, sim.update_outputs()))
    assert y["capsule.a_d"] == pytest.approx(g - gravity, rel=1e-6)
    assert abs(g - gravity) > 1e-3                 # a start 0.1 % slow of the terminal rate
    # level to the solve's accuracy: it accepts 1e-8 m/s2 of residual and leaves a
    # tilt of 4.5e-8 rad here, which shifts 1.5e-7 of the load between the legs
    assert y["capsule.tilt"] < 1e-6 and y["capsule.v_d"] == pytest.approx(p.init.v_d, rel=1e-12)
    assert y["capsule.drag"] == pytest.approx(steady["drag"], rel=1e-7)
    for k in (1, 2, 3):
        assert y[f"harness.leg[{k}].tension"] == pytest.approx(steady["leg_tension"], rel=1e-6)
        assert y[f"chute[{k}].tension"] == pytest.approx(steady["riser_tension"], rel=1e-6)
        assert y[f"chute[{k}].alpha"] == pytest.approx(steady["phi"], rel=1e-6)


def test_the_attitude_is_disturbed_and_settles(run):
    """The figure's story: the gust at 30 s swings the capsule by degrees and loads a leg
    by 8 % over its share; by the end of the run both are gone."""
    c, r = run
    t, tilt = r["time"], r["capsule.tilt"]
    legs = np.array([r[f"harness.leg[{k}].tension"] for k in (1, 2, 3)])
    assert math.degrees(np.max(tilt[(t > 30.0) & (t < 40.0)])) > 5.0
    assert np.max(legs) > 1.08 * legs[0, -1]
    assert math.degrees(np.max(tilt[t > 120.0])) < 0.01
    assert np.ptp(legs[:, t > 120.0]) < 1e-3 * legs[0, -1]


def test_body_to_ned_is_the_3_2_1_rotation():
    for phi, theta, psi in [(0.3, -0.2, 1.1), (0.0, math.pi / 2 - 1e-9, 0.0), (-2.0, 0.4, -3.0)]:
        expected = ref.quat_to_dcm(ref.euler_321_to_quat(psi, theta, phi))
        np.testing.assert_allclose(body_to_ned(phi, theta, psi), expected, atol=1e-12)
    stacked = body_to_ned(np.array([0.1, 0.2]), np.array([0.0, 0.3]), np.array([0.5, 0.0]))
    assert stacked.shape == (2, 3, 3)


def test_the_capsule_figure_and_the_run_plot_show_the_capsule(run, tmp_path):
    c, r = run
    path = capsule_figure(c, r, tmp_path / "case14.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 30000
    panels = _panels({"n_chutes": 3, "rigid_capsule": True, "harness_legs": 3})
    names = [name for _, _, columns in panels for name in columns]
    assert names[-8:] == ["capsule.phi", "capsule.theta", "capsule.psi", "capsule.tilt",
                          "harness.leg[1].tension", "harness.leg[2].tension",
                          "harness.leg[3].tension", "capsule.drag"]
    assert len(_panels({"n_chutes": 2})) == 4
    assert len(_panels({"n_chutes": 2, "rigid_capsule": True, "harness_legs": 0})) == 7


def test_a_steady_state_case_without_stated_figures_is_refused(tmp_path):
    text = (CASES / "case14_rigid_capsule_harness.toml").read_text()
    text = text[:text.index("[expected.")]
    path = tmp_path / "bare.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=r'bare.toml: \[reference\] kind = "steady_state" '
                                         r"states its closed forms as \[expected.<name>\]"):
        verify(cases=[path], report_dir=tmp_path / "report", progress=lambda _: None)


@pytest.mark.slow   # the three-canopy FMU's build and a 175 s run through it
def test_verify_passes_case14_through_the_fmu(fmu_factory):
    c = case("case14")
    row = verify_case(c, fmu_factory(3))
    assert row["ok"] and row["errors"] == {} and len(row["figures"]) == 8
    computed = {f["name"]: f for f in row["figures"]}
    assert all(f["ok"] for f in row["figures"]), computed
    cf = closed_form_at_end(c, row["result"])
    assert convert(computed["v_down"]["computed"], "ft/s", "m/s") == pytest.approx(cf["V"], rel=CLOSE)
    assert convert(computed["leg_tension"]["computed"], "lbf", "N") == pytest.approx(
        cf["leg_tension"], rel=CLOSE)
