"""Dispersion files: the keys and distributions they accept, the errors naming what is
wrong, and the draws (each run from its own stream; the distributions' moments)."""

import math

import numpy as np
import pytest
from scipy import stats

from parafmu.model import load_case
from parafmu.model.parameters import LBM, ParameterError
from parafmu.montecarlo.dispersions import (DispersionError, apply, check_fits,
                                            load_dispersions, sample)

from conftest import CASES


def write(tmp_path, text):
    path = tmp_path / "d.toml"
    path.write_text(text)
    return path


def test_keys_units_and_canopies(tmp_path):
    path = write(tmp_path, """
["capsule.mass"]
dist = "normal"
mean = "20862.9 lb"
std = "300 lb"

[chute.CA]                       # nested spelling of "chute.CA"
dist = "uniform"
low = 0.80
high = 0.90

["chute.2.reef1_disreef"]
dist = "truncnormal"
mean = "4 s"
std = "300 ms"
low = "3 s"
high = "5 s"

["init.h"]
dist = "lognormal"
median = "5000 ft"
sigma = 0.1

["riser.model"]
dist = "choice"
values = ["elastic", "rigid"]
weights = [3, 1]

["chute.init_flyout"]
dist = "uniform"
low = "0 deg"
high = "10 deg"
independent = true
""")
    d = {x.key: x for x in load_dispersions(path)}
    assert list(d) == ["capsule.mass", "chute.CA", "chute.2.reef1_disreef", "init.h",
                       "riser.model", "chute.init_flyout"]
    assert d["capsule.mass"].args == pytest.approx({"mean": 20862.9 * LBM, "std": 300 * LBM})
    assert d["chute.2.reef1_disreef"].args["std"] == pytest.approx(0.3)
    assert d["chute.2.reef1_disreef"].chutes == (2,)
    assert d["init.h"].args["median"] == pytest.approx(1524.0)
    assert d["riser.model"].args == {"values": (1, 0), "weights": (0.75, 0.25)}
    assert d["chute.init_flyout"].args["high"] == pytest.approx(math.radians(10))
    assert d["chute.CA"].targets(2) == [["chute[1].CA", "chute[2].CA"]]
    assert d["chute.init_flyout"].columns(2) == ["chute.1.init_flyout", "chute.2.init_flyout"]
    assert d["chute.2.reef1_disreef"].targets(2) == [["chute[2].reef1_disreef"]]


@pytest.mark.parametrize("text, message", [
    ('["capsule.mas"]\ndist = "normal"\nmean = 1\nstd = 1',
     '["capsule.mas"]: unknown key (did you mean capsule.mass'),
    ('["capsule.mass"]\ndist = "gauss"\nmean = "1 kg"',
     '["capsule.mass"] dist = gauss: unknown distribution (accepted: normal, uniform, '
     'truncnormal, lognormal, choice)'),
    ('["capsule.mass"]\ndist = "normal"\nmean = "1 kg"\nsigma = "1 kg"',
     '["capsule.mass"] sigma: unknown argument of normal (accepted: mean, std)'),
    ('["capsule.mass"]\ndist = "normal"\nmean = "1 kg"',
     '["capsule.mass"]: normal needs std'),
    ('["capsule.mass"]\ndist = "normal"\nmean = "1 kg"\nstd = "-3 lb"',
     '["capsule.mass"] std = -3 lb: must be > 0'),
    ('["capsule.mass"]\ndist = "normal"\nmean = "3 ft"\nstd = "1 lb"',
     '["capsule.mass"] mean = 3 ft: ft is not a unit of a mass in kg'),
    ('["capsule.mass"]\ndist = "normal"\nmean = "0.2 lb"\nstd = "1 lb"',
     '["capsule.mass"] mean = 0.2 lb: must be >= 0.220462 lb: parachute loads weigh'),
    ('["chute.CA"]\ndist = "uniform"\nlow = 0.9\nhigh = 0.8',
     '["chute.CA"] high = 0.8: must be above low = 0.9'),
    ('["chute.CA"]\ndist = "uniform"\nlow = "12 deg"\nhigh = 0.8',
     '["chute.CA"] low = 12 deg: a plain number is expected, without a unit'),
    ('["chute.17.CA"]\ndist = "uniform"\nlow = 0.8\nhigh = 0.9',
     '["chute.17.CA"]: 17 is no canopy number (1..16)'),
    ('["riser.model"]\ndist = "uniform"\nlow = 0\nhigh = 1',
     '["riser.model"] dist = "uniform": riser.model is an enumeration: dist = "choice"'),
    ('["riser.model"]\ndist = "choice"\nvalues = ["elastic", "bungee"]',
     '["riser.model"] values[2] = bungee: must be one of rigid, elastic, locked'),
    ('["riser.model"]\ndist = "choice"\nvalues = ["elastic"]\nweights = [1, 2]',
     '["riser.model"] weights: must be 1 numbers >= 0'),
    ('["init.h"]\ndist = "lognormal"\nmedian = "1000 ft"\nsigma = -1',
     '["init.h"] sigma = -1: must be a plain number > 0'),
    ('["windfield.profile"]\ndist = "uniform"\nlow = 0\nhigh = 1',
     '["windfield.profile"]: a table is not dispersed row by row; disperse '
     'windfield.profile_scale'),
    ('["capsule.mass"]\nmean = 1', '["capsule.mass"]: no dist (one of normal,'),
    ('["chute.CA"]\ndist = "uniform"\nlow = 0.8\nhigh = 0.9\n'
     '["chute.2.CA"]\ndist = "uniform"\nlow = 0.8\nhigh = 0.9',
     '["chute.2.CA"]: disperses what ["chute.CA"] already does'),
    ('["init.h"]\ndist = "uniform"\nlow = "1 ft"\nhigh = "2 ft"\nindependent = true',
     '["init.h"] independent: unknown argument of uniform (accepted: high, low)'),
    ('x = 1', 'x = 1: expected a table ["x"] with dist and its arguments'),
    ('["capsule.mass"\n', 'not valid TOML'),
])
def test_bad_files_name_the_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(DispersionError) as info:
        load_dispersions(path)
    assert str(info.value).startswith(f"{path}: ")
    assert message in str(info.value)


def test_a_canopy_the_case_has_not(tmp_path):
    d = load_dispersions(write(tmp_path, '["chute.3.CA"]\ndist = "uniform"\nlow = 0.8\nhigh = 0.9'))
    with pytest.raises(DispersionError, match=r'\["chute.3.CA"\]: no canopy 3 \(the case has 2\)'):
        check_fits(d, 2)


def test_each_run_draws_from_its_own_stream(tmp_path):
    d = load_dispersions(write(tmp_path, """
["capsule.mass"]
dist = "normal"
mean = "10000 kg"
std = "100 kg"
["chute.CA"]
dist = "uniform"
low = 0.8
high = 0.9
independent = true
"""))
    first = [sample(d, 7, run, 2) for run in range(5)]
    again = [sample(d, 7, run, 2) for run in reversed(range(5))][::-1]
    assert first == again                          # the order of the runs does not matter
    assert sample(d, 8, 0, 2) != first[0]
    # the stream is numpy's default_rng([seed, run]), the dispersions in file order
    rng = np.random.default_rng([7, 3])
    expected = {"capsule.mass": rng.normal(10000, 100), "chute.1.CA": rng.uniform(0.8, 0.9),
                "chute.2.CA": rng.uniform(0.8, 0.9)}
    assert first[3] == expected


def test_the_distributions_have_their_moments(tmp_path):
    """4000 draws of each against scipy.stats' moments (to 5 standard errors)."""
    d = load_dispersions(write(tmp_path, """
["init.v_n"]
dist = "truncnormal"
mean = "1 m/s"
std = "2 m/s"
low = "0 m/s"
high = "3 m/s"
["init.h"]
dist = "lognormal"
median = "1000 m"
sigma = 0.2
["riser.model"]
dist = "choice"
values = ["rigid", "elastic", "locked"]
weights = [1, 2, 1]
"""))
    draws = [sample(d, 1, run, 2) for run in range(4000)]
    n = len(draws)
    for key, reference in [("init.v_n", stats.truncnorm(-0.5, 1.0, loc=1.0, scale=2.0)),
                           ("init.h", stats.lognorm(0.2, scale=1000.0))]:
        x = np.array([row[key] for row in draws])
        assert abs(x.mean() - reference.mean()) < 5 * reference.std() / math.sqrt(n), key
        assert abs(x.std() / reference.std() - 1) < 5 / math.sqrt(2 * n), key
        assert reference.support()[0] <= x.min() and x.max() <= reference.support()[1]
    counts = np.bincount([row["riser.model"] for row in draws], minlength=3) / n
    assert counts == pytest.approx([0.25, 0.5, 0.25], abs=5 * math.sqrt(0.25 / n))


def test_apply_sets_the_values_and_refuses_a_value_out_of_range(tmp_path):
    nominal = load_case(CASES / "case01_constant_density.toml").params
    profile = ((0.0, 1.0, 2.0, 0.0), (1000.0, 10.0, -4.0, 0.5))
    nominal = nominal.with_values({"windfield.profile": profile})
    d = load_dispersions(write(tmp_path, """
["chute.CA"]
dist = "uniform"
low = 0.8
high = 0.9
["windfield.profile_scale"]
dist = "uniform"
low = 0.5
high = 1.5
"""))
    params = apply(nominal, d, {"chute.CA": 0.81, "windfield.profile_scale": 0.5})
    assert [c.CA for c in params.chutes] == [0.81, 0.81]
    assert params.windfield.profile == ((0.0, 0.5, 1.0, 0.0), (1000.0, 5.0, -2.0, 0.25))
    with pytest.raises(ParameterError, match=r"chute\[1\].CA = 11.0"):
        apply(nominal, d, {"chute.CA": 11.0, "windfield.profile_scale": 1.0})
    with pytest.raises(ParameterError, match=r"windfield.profile\[2\]"):
        apply(nominal, d, {"chute.CA": 0.8, "windfield.profile_scale": 40.0})


def test_the_documented_example_loads(tmp_path):
    import re
    text = (CASES.parent / "docs" / "dispersion-files.md").read_text()
    path = write(tmp_path, re.search(r"```toml\n(.*?)```", text, re.S).group(1))
    assert [d.key for d in load_dispersions(path)] == [
        "capsule.mass", "chute.CA", "chute.2.reef1_disreef", "riser.model"]
