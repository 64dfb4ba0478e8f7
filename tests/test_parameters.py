"""The parameter object: validation messages, names, packing."""

import math

import numpy as np
import pytest

from parafmu.model.parameters import (C, G, AtmosphereParameters, CapsuleParameters,
                                      ChuteParameters, ParameterError, Parameters,
                                      RiserParameters, pack)


@pytest.mark.parametrize("values, name, accepted", [
    ({"capsule.mass": -1.0}, "capsule.mass", "> 0 [kg]"),
    ({"chute[2].mass": 0.0}, "chute[2].mass", "> 0 [kg]"),
    ({"chute[1].area": 0.0}, "chute[1].area", "> 0 [m2]"),
    ({"chute[1].area": math.nan}, "chute[1].area", "a finite number >= 0 [m2]"),
    ({"chute[2].riser_length": 0.0}, "chute[2].riser_length", "> 0 [m]"),
    ({"chute[1].riser_stiffness": math.inf}, "chute[1].riser_stiffness", "> 0 [N/m]"),
    ({"atmosphere.model": 7}, "atmosphere.model", "0 (constant), 1 (exponential), 2 (us1976)"),
    ({"riser.model": -1}, "riser.model", "0 (rigid), 1 (elastic), 2 (locked)"),
    ({"aero.angle": "sideways"}, "aero.angle", "0 (wind)"),
    ({"init.h": -5.0}, "init.h", "> 0 [m]"),
    ({"solver.max_step": 0.0}, "solver.max_step", "> 0 and <= 1 [s]"),
    ({"chute[1].alpha_trim": 4.0}, "chute[1].alpha_trim", "<= 3.14159"),
])
def test_out_of_range_values_name_the_parameter_and_range(values, name, accepted):
    with pytest.raises(ParameterError) as info:
        Parameters().with_values(values)
    assert info.value.name == name
    assert accepted in str(info.value) and name in str(info.value)


@pytest.mark.parametrize("name", ["capsule.weight", "chute[3].mass", "chute[0].mass",
                                  "nosuch.thing", "chute[x].mass"])
def test_unknown_names_are_refused(name):
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({name: 1.0})
    assert info.value.name == name


def test_defaults_are_the_reports_system():
    p = Parameters()
    lbm, ft = 0.45359237, 0.3048
    assert p.n_chutes == 2
    assert p.capsule.mass == pytest.approx(20862.9 * lbm, rel=1e-12)
    assert p.chutes[0].mass == pytest.approx(328.087 * lbm, rel=1e-12)
    assert p.chutes[0].area == pytest.approx(10562.9 * ft**2, rel=1e-12)
    assert p.chutes[0].nominal_diameter == pytest.approx(116.0 * ft, rel=2e-3)
    assert p.chutes[0].riser_length == pytest.approx(150 * ft)
    assert p.atmosphere.rho0 == pytest.approx(2.05e-3 * 515.3788184, rel=1e-9)
    assert p.riser.model == 1  # elastic


def test_enum_names_and_codes_are_equivalent():
    assert Parameters(riser=RiserParameters(model="rigid")).riser.model == 0
    assert Parameters(atmosphere=AtmosphereParameters(model="us1976")).atmosphere.model == 2


def test_packed_arrays_follow_the_declarations():
    p = Parameters(chutes=(ChuteParameters(area=10.0), ChuteParameters(area=20.0, ref_length=3.0)),
                   capsule=CapsuleParameters(mass=123.0))
    glob, chutes, tables = pack(p)
    assert glob[G.capsule_mass] == 123.0
    assert chutes[:, C.area].tolist() == [10.0, 20.0]
    assert chutes[0, C.ref_length] == p.chutes[0].nominal_diameter and chutes[1, C.ref_length] == 3.0
    assert tables.shape == (4, 1, 4) and np.isnan(tables).all()   # no rows in use


def test_profile_rows_must_increase_in_altitude():
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({"windfield.profile": ((100.0, 0, 0, 0), (50.0, 1, 0, 0))})
    assert info.value.name == "windfield.profile[2]"
