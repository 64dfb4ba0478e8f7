"""A canopy's size is one fact: S0 = pi D0^2 / 4, given by ``area`` or ``D0``."""

import math

import pytest

from parafmu.model.cases import CaseError, load_case
from parafmu.model.parameters import FT, ParameterError, Parameters

from conftest import CASES


def test_the_default_canopy_derives_its_diameter_from_the_area():
    chute = Parameters().chutes[0]
    assert chute.D0 == 0.0
    assert chute.reference_area == pytest.approx(10562.9 * FT**2, rel=1e-15)
    assert chute.nominal_diameter == pytest.approx(math.sqrt(4 * 10562.9 / math.pi) * FT, rel=1e-15)
    assert chute.damping_length == chute.nominal_diameter


def test_a_diameter_alone_gives_the_area():
    chute = Parameters().with_values({"chute[1].D0": 60 * FT, "chute[1].area": 0.0}).chutes[0]
    assert chute.reference_area == pytest.approx(math.pi * (60 * FT) ** 2 / 4, rel=1e-15)
    assert chute.nominal_diameter == 60 * FT


def test_a_diameter_that_disagrees_with_the_area_is_refused_naming_both():
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({"chute[2].D0": 80 * FT, "chute[2].area": 10568 * FT**2})
    text = str(info.value)
    assert info.value.name == "chute[2].D0" and "chute[2].area" in text
    assert "sqrt(4 S0 / pi) = 35.356" in text and "set the other to 0" in text
    # only D0 set: the default area disagrees, and says so (never silently kept)
    with pytest.raises(ParameterError, match=r"chute\[1\]\.area = 981\.3"):
        Parameters().with_values({"chute[1].D0": 60 * FT})


def test_agreeing_values_to_a_tenth_of_a_percent_are_accepted():
    chute = Parameters().with_values({"chute[1].D0": 116 * FT}).chutes[0]   # 115.97 ft
    assert chute.nominal_diameter == 116 * FT


def test_no_size_is_refused():
    with pytest.raises(ParameterError, match=r"chute\[1\]\.area = 0\.0 .*needs a size"):
        Parameters().with_values({"chute[1].area": 0.0})


def test_the_packed_core_reads_the_derived_geometry():
    params = Parameters().with_values({"chute[1].D0": 60 * FT, "chute[1].area": 0.0})
    from parafmu.model.parameters import C
    _, chutes, _ = params.packed
    assert chutes[0, C.area] == pytest.approx(math.pi * (60 * FT) ** 2 / 4, rel=1e-15)
    assert chutes[0, C.D0] == 60 * FT and chutes[0, C.ref_length] == 60 * FT
    assert chutes[1, C.D0] == pytest.approx(math.sqrt(4 * 10562.9 / math.pi) * FT, rel=1e-15)


def test_a_case_file_may_give_the_diameter_alone(tmp_path):
    text = (CASES / "case01_constant_density.toml").read_text()
    assert 'area = "10562.9 ft**2"' in text
    path = tmp_path / "d0.toml"
    path.write_text(text.replace('area = "10562.9 ft**2"', 'D0 = "60 ft"'))
    chute = load_case(path).params.chutes[0]
    assert chute.reference_area == pytest.approx(math.pi * (60 * FT) ** 2 / 4, rel=1e-15)
    both = tmp_path / "both.toml"
    both.write_text(text.replace('area = "10562.9 ft**2"', 'area = "10568 ft**2"\nD0 = "80 ft"'))
    with pytest.raises((CaseError, ParameterError), match="D0"):
        load_case(both)
