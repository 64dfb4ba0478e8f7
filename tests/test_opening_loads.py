"""Opening loads against Pflanz's closed form, through the FMU.

A body of mass m at v0, no gravity, its drag area growing from 0 to (C_D S)_f in t_f as
(t/t_f)^n, obeys m dv/dt = -q (C_D S)_f (t/t_f)^n, so (written here, independently of
the model)

    1/v - 1/v0 = rho (C_D S)_f t^(n+1) / (2 m (n+1) t_f^n)        (t <= t_f)

and after t_f the same with the full area. The opening-load factor is
C_k = F_max / (q0 (C_D S)_f), a function of n and the ballistic parameter
A = rho (C_D S)_f v0 t_f / (2 m). The model: the locked system (one body) under two
canopies inflating from zero drag area at t = 0, gravity 0, constant density.
"""

import math

import fmpy
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from parafmu.model.interface import fmu_values
from parafmu.model.parameters import Parameters

pytestmark = pytest.mark.fmu

RHO, V0, STEPS_PER_FILL = 1.225, 100.0, 1000


def pflanz_speed(t, *, m, cds, t_fill, n):
    """v(t) of the closed form (before and after the end of the fill)."""
    t = np.asarray(t, dtype=float)
    during = RHO * cds * np.minimum(t, t_fill) ** (n + 1) / (2 * m * (n + 1) * t_fill ** n)
    after = RHO * cds * np.maximum(t - t_fill, 0.0) / (2 * m)
    return 1.0 / (1.0 / V0 + during + after)


def pflanz_force(t, *, m, cds, t_fill, n):
    """F(t) = q (C_D S)(t) of the closed form [N]."""
    v = pflanz_speed(t, m=m, cds=cds, t_fill=t_fill, n=n)
    share = np.minimum(np.asarray(t, dtype=float) / t_fill, 1.0) ** n
    return 0.5 * RHO * v * v * cds * share


def opening_load_factor(*, m, cds, t_fill, n):
    """C_k: the force's maximum (inside the fill: it only falls after) over q0 (C_D S)_f."""
    best = minimize_scalar(lambda t: -pflanz_force(t, m=m, cds=cds, t_fill=t_fill, n=n),
                           bounds=(0.0, t_fill), method="bounded",
                           options={"xatol": 1e-12 * t_fill})
    return -best.fun / (0.5 * RHO * V0 ** 2 * cds)


@pytest.mark.parametrize("n", [1.0, 2.0, 6.0])
@pytest.mark.parametrize("ballistic", [0.1, 1.0, 10.0])
def test_inflation_reproduces_pflanz_through_the_fmu(fmu, n, ballistic):
    base = Parameters().with_values({"environment.gravity": 0.0, "riser.model": "locked",
                                     "atmosphere.model": "constant", "atmosphere.rho0": RHO,
                                     "init.h": 20000.0, "init.v_d": V0})
    m = base.total_mass
    cds = sum(c.reference_area * c.CA for c in base.chutes)
    t_fill = 2 * m * ballistic / (RHO * cds * V0)
    step = t_fill / STEPS_PER_FILL
    params = base.with_values({
        **{f"chute[{i}].fill_start": 0.0 for i in (1, 2)},
        **{f"chute[{i}].fill_time": t_fill for i in (1, 2)},
        **{f"chute[{i}].fill_exponent": n for i in (1, 2)},
        "solver.max_step": step})
    result = fmpy.simulate_fmu(str(fmu), stop_time=3 * t_fill, output_interval=step,
                               start_values=fmu_values(params),
                               output=["capsule.v_d", "capsule.a_d"])
    t = result["time"]
    assert t[-1] == pytest.approx(3 * t_fill)
    speed = pflanz_speed(t, m=m, cds=cds, t_fill=t_fill, n=n)
    force = pflanz_force(t, m=m, cds=cds, t_fill=t_fill, n=n)
    # RK4 at a thousand steps per fill: the speed to 1e-9 (measured 1e-12), C_k to the
    # sampling of the maximum (measured below 1e-6)
    assert np.max(np.abs(result["capsule.v_d"] - speed)) <= 1e-9 * V0
    model_force = -m * result["capsule.a_d"]          # the drag decelerates the one body
    assert np.max(np.abs(model_force - force)) <= 1e-9 * force.max()
    c_k = model_force.max() / (0.5 * RHO * V0 ** 2 * cds)
    assert c_k == pytest.approx(opening_load_factor(m=m, cds=cds, t_fill=t_fill, n=n), rel=1e-5)


def test_the_closed_form_load_factor_has_pflanz_limits():
    """Independent check of the reference itself: a heavy body (A -> 0) keeps its speed,
    C_k -> 1; a light one (large A) opens at a fraction of q0 (C_D S)_f."""
    m, cds, n = 1000.0, 100.0, 1.0
    heavy = opening_load_factor(m=m, cds=cds, t_fill=2 * m * 1e-4 / (RHO * cds * V0), n=n)
    light = opening_load_factor(m=m, cds=cds, t_fill=2 * m * 10.0 / (RHO * cds * V0), n=n)
    assert heavy == pytest.approx(1.0, abs=1e-3) and light < 0.2


def test_inflation_is_off_by_default_and_the_law_is_its_parameters():
    chute = Parameters().chutes[0]
    assert chute.fill_start < 0.0 and chute.fill_time > 0.0 and chute.fill_exponent == 1.0
