"""Case files: units, overrides, and errors that name the key."""

import math

import pytest

from parafmu.model.cases import CaseError, case_files, load_case

from conftest import CASES

MINIMAL = """
[meta]
id = "t"
title = "test"
[run]
stop_time = "10 s"
step = "0.1 s"
"""


def write(tmp_path, text):
    path = tmp_path / "case.toml"
    path.write_text(MINIMAL + text)
    return path


def test_all_shipped_cases_load():
    files = case_files(CASES)
    assert len(files) >= 5
    assert sorted(case_files()) and {f.name for f in case_files()} == {f.name for f in files}
    for path in files:
        c = load_case(path)
        assert c.meta["assumptions"] and c.meta["source"] and c.stop_time > c.step > 0


def test_units_are_converted_to_si(tmp_path):
    c = load_case(write(tmp_path, """
[capsule]
mass = "20862.9 lb"
[chute]
area = "10562.9 ft**2"
alpha_trim = "13.33 deg"
CN_alpha = 0.225
[chute.2]
init_azimuth = "180 deg"
[atmosphere]
rho0 = "2.05e-3 slug/ft**3"
[aero]
q_fixed = "1.24 psf"
[init]
h = "5000 ft"
v_d = "34.19 fps"
"""))
    p = c.params
    assert p.capsule.mass == pytest.approx(20862.9 * 0.45359237)
    assert p.chutes[1].area == pytest.approx(10562.9 * 0.3048**2)
    assert p.chutes[0].alpha_trim == pytest.approx(math.radians(13.33))
    assert p.chutes[0].init_azimuth == 0.0 and p.chutes[1].init_azimuth == pytest.approx(math.pi)
    assert p.atmosphere.rho0 == pytest.approx(2.05e-3 * 515.3788184, rel=1e-9)
    assert p.aero.q_fixed == pytest.approx(1.24 * 47.88025898, rel=1e-9)
    assert p.init.h == pytest.approx(1524.0) and p.init.v_d == pytest.approx(34.19 * 0.3048)


@pytest.mark.parametrize("text, message", [
    ("[chute]\naera = \"1 m**2\"", "[chute] aera: unknown key"),
    ("[capsule]\nweight = \"1 lbf\"", "[capsule] weight: unknown key"),
    ("[wheels]\nn = 3", "wheels: unknown key"),
    # ranges in the unit written (0.1 kg = 0.220462 lb; 0.1 m = 0.328084 ft)
    ("[capsule]\nmass = \"-5 kg\"", "[capsule] mass = -5 kg: must be >= 0.1 kg: parachute loads"),
    ("[capsule]\nmass = \"0.2 lb\"", "[capsule] mass = 0.2 lb: must be >= 0.220462 lb"),
    ("[chute]\narea = \"-10568 ft2\"", "[chute] area = -10568 ft2: must be >= 0 ft2"),
    ("[chute]\narea = \"0 ft**2\"", "[chute] area = 0 ft**2: not accepted: > 0 [m2], or D0 > 0 [m]: "
                                    "the canopy needs a size"),
    ("[chute]\nriser_length = \"0 ft\"", "[chute] riser_length = 0 ft: must be >= 0.328084 ft"),
    ("[chute.2]\nriser_length = \"2000 m\"", "[chute.2] riser_length = 2000 m: must be <= 1000 m"),
    ("[chute]\nmass = \"nan kg\"", "[chute] mass = nan kg: not a finite number"),
    ("[atmosphere]\nmodel = \"martian\"",
     "[atmosphere] model = martian: must be one of constant, exponential, us1976"),
    ("[init]\nh = \"3 kg\"", "[init] h = 3 kg: kg is not a unit of a length in m"),
    ("[chute]\nalpha_trim = 13.33", "[chute] alpha_trim = 13.33: needs a unit (an angle in rad"),
    ("[chute.3]\nCA = 0.8", "[chute.3]: no such parachute"),
    ("[system]\nchutes = 0", "[system] chutes = 0"),
    ("[expected.x]\nfigure = \"q_start\"", "[expected.x]: figure and value are required"),
])
def test_bad_case_files_name_the_key(tmp_path, text, message):
    with pytest.raises(CaseError) as info:
        load_case(write(tmp_path, text))
    assert message in str(info.value)
    assert "case.toml" in str(info.value)


def test_expected_tolerance_defaults_to_the_stated_digits(tmp_path):
    c = load_case(write(tmp_path, '[expected.q]\nfigure = "q_start"\nvalue = "1.198 psf"\n'))
    (e,) = c.expected
    assert (e.value, e.unit, e.tolerance) == (1.198, "psf", pytest.approx(5e-4))


def test_tables_with_units(tmp_path):
    c = load_case(write(tmp_path, """
[aero]
table = [["0 deg", 0.85, 0.0], ["10 deg", 0.84, 0.15]]
[windfield]
profile = [["0 ft", "0 ft/s", "0 ft/s", "0 ft/s"], ["1000 ft", "10 ft/s", "0 ft/s", "0 ft/s"]]
"""))
    assert c.params.aero.table == ((0.0, 0.85, 0.0), (pytest.approx(math.radians(10)), 0.84, 0.15))
    assert c.params.windfield.profile[1] == (pytest.approx(304.8), pytest.approx(3.048), 0.0, 0.0)
    with pytest.raises(CaseError) as info:
        load_case(write(tmp_path, '[aero]\ntable = [["0 deg", 0.85]]'))
    assert "[aero] table[1]: expected a row of 3 values" in str(info.value)
