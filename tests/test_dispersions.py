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


#: Three normal keys, a uniform and an independent one, for the correlation errors.
NORMALS = """
["windfield.n"]
dist = "normal"
mean = "2 m/s"
std = "1 m/s"
["windfield.e"]
dist = "normal"
mean = "0 m/s"
std = "1 m/s"
["windfield.d"]
dist = "normal"
mean = "0 m/s"
std = "0.5 m/s"
["init.h"]
dist = "uniform"
low = "900 m"
high = "1100 m"
["chute.CA"]
dist = "normal"
mean = 0.85
std = 0.01
independent = true
"""


@pytest.mark.parametrize("text, message", [
    ('["capsule.mas"]\ndist = "normal"\nmean = 1\nstd = 1',
     '["capsule.mas"]: unknown key (did you mean capsule.mass'),
    ('["capsule.mass"]\ndist = "gauss"\nmean = "1 kg"',
     '["capsule.mass"] dist = gauss: unknown distribution (accepted: normal, uniform, '
     'truncnormal, lognormal, triangular, bernoulli, choice)'),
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
    # lognormal by its median or its mean
    ('["init.h"]\ndist = "lognormal"\nsigma = 0.1',
     '["init.h"]: lognormal needs median or mean (its arguments: median or mean, sigma)'),
    ('["init.h"]\ndist = "lognormal"\nmedian = "1000 ft"\nmean = "1100 ft"\nsigma = 0.1',
     '["init.h"]: lognormal takes median or mean, not both (median = 1000 ft, mean = 1100 ft)'),
    ('["init.v_n"]\ndist = "lognormal"\nmean = "-1 ft/s"\nsigma = 0.1',
     '["init.v_n"] mean = -1 ft/s: must be > 0 (a lognormal quantity is positive)'),
    ('["init.h"]\ndist = "lognormal"\nmedian = "1000 ft"',
     '["init.h"]: lognormal needs sigma (its arguments: median or mean, sigma)'),
    # triangular
    ('["chute.CA"]\ndist = "triangular"\nlow = 0.9\nmode = 0.9\nhigh = 0.9',
     '["chute.CA"] high = 0.9: must be above low = 0.9'),
    ('["chute.CA"]\ndist = "triangular"\nlow = 0.8\nmode = 0.95\nhigh = 0.9',
     '["chute.CA"] mode = 0.95: must lie within low .. high (0.8 .. 0.9)'),
    ('["chute.CA"]\ndist = "triangular"\nlow = 0.8\nhigh = 0.9',
     '["chute.CA"]: triangular needs mode (its arguments: low, mode, high)'),
    # uniform, truncnormal
    ('["init.h"]\ndist = "uniform"\nlow = "2 ft"\nhigh = "2 ft"',
     '["init.h"] high = 2 ft: must be above low = 2 ft'),
    ('["init.h"]\ndist = "truncnormal"\nmean = "5 ft"\nstd = "0 ft"\nlow = "1 ft"\n'
     'high = "9 ft"', '["init.h"] std = 0 ft: must be > 0'),
    ('["init.h"]\ndist = "truncnormal"\nmean = "5 ft"\nstd = "1 ft"\nlow = "9 ft"\n'
     'high = "1 ft"', '["init.h"] high = 1 ft: must be above low = 9 ft'),
    ('["init.h"]\ndist = "truncnormal"\nmean = "10 ft"\nstd = "1 ft"\nlow = "1 ft"\n'
     'high = "9 ft"', '["init.h"] mean = 10 ft: must lie within low .. high'),
    # bernoulli: flags only, 0 <= p <= 1
    ('["init.equilibrium"]\ndist = "bernoulli"\np = 1.5',
     '["init.equilibrium"] p = 1.5: must be a plain number within 0 .. 1 (the probability '
     'of true)'),
    ('["init.equilibrium"]\ndist = "bernoulli"\np = -0.1',
     '["init.equilibrium"] p = -0.1: must be a plain number within 0 .. 1'),
    ('["init.equilibrium"]\ndist = "bernoulli"\np = "0.5"',
     '["init.equilibrium"] p = "0.5": must be a plain number within 0 .. 1'),
    ('["init.equilibrium"]\ndist = "bernoulli"', '["init.equilibrium"]: bernoulli needs p'),
    ('["capsule.mass"]\ndist = "bernoulli"\np = 0.5',
     '["capsule.mass"] dist = "bernoulli": capsule.mass is a real quantity in kg, not a flag '
     '(true/false): one of normal, uniform, truncnormal, lognormal, triangular'),
    ('["riser.model"]\ndist = "bernoulli"\np = 0.5',
     '["riser.model"] dist = "bernoulli": riser.model is an enumeration: dist = "choice"'),
    ('["init.equilibrium"]\ndist = "uniform"\nlow = 0\nhigh = 1',
     '["init.equilibrium"] dist = "uniform": init.equilibrium is a flag: dist = "bernoulli" '
     'with p (the probability of true), or dist = "choice" with its values'),
    ('["init.equilibrium"]\ndist = "normal"\nmean = 0.5\nstd = 0.1',
     '["init.equilibrium"] dist = "normal": init.equilibrium is a flag: dist = "bernoulli"'),
    # correlated pairs
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]\nrho = 1.0',
     '[[correlation]] 1 (pair = ["windfield.n", "windfield.e"]): rho = 1.0: must be a plain '
     'number with -1 < rho < 1'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]\nrho = -1.2',
     '[[correlation]] 1 (pair = ["windfield.n", "windfield.e"]): rho = -1.2: must be a plain '
     'number with -1 < rho < 1'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]\nrho = "0.5"',
     'rho = "0.5": must be a plain number with -1 < rho < 1'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.n"]\nrho = 0.5',
     '[[correlation]] 1: pair = ["windfield.n", "windfield.n"]: must be two different '
     'dispersed keys'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n"]\nrho = 0.5',
     '[[correlation]] 1: pair = ["windfield.n"]: must be two different dispersed keys'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "capsule.mass"]\nrho = 0.5',
     '[[correlation]] 1 (pair = ["windfield.n", "capsule.mass"]): capsule.mass is not '
     'dispersed in this file'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "init.h"]\nrho = 0.5',
     '[[correlation]] 1 (pair = ["windfield.n", "init.h"]): init.h has dist = "uniform": '
     'only normal keys are correlated'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "chute.CA"]\nrho = 0.5',
     '(pair = ["windfield.n", "chute.CA"]): chute.CA has independent = true'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]\nrho = 0.5\n'
     '[[correlation]]\npair = ["windfield.d", "windfield.n"]\nrho = 0.5',
     '[[correlation]] 2 (pair = ["windfield.d", "windfield.n"]): windfield.n is already '
     'correlated with windfield.e (each key in one pair at most)'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]\nr = 0.5',
     '[[correlation]] 1: r: unknown argument (accepted: pair, rho)'),
    (NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]',
     '[[correlation]] 1: needs rho'),
    (NORMALS + '[correlation]\npair = ["windfield.n", "windfield.e"]\nrho = 0.5',
     '[correlation]: write each correlated pair as an array table [[correlation]]'),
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
    first, second = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert [d.key for d in load_dispersions(write(tmp_path, first))] == [
        "capsule.mass", "chute.CA", "chute.2.reef1_disreef", "riser.model"]
    d = load_dispersions(write(tmp_path, second))
    assert [(x.key, x.dist) for x in d] == [
        ("capsule.mass", "lognormal"), ("chute.CA", "triangular"),
        ("init.equilibrium", "bernoulli"), ("windfield.n", "normal"),
        ("windfield.e", "normal")]
    assert d[3].correlated == ("windfield.e", 0.5, True)
    nominal = load_case(CASES / "case01_constant_density.toml").params
    params = apply(nominal, d, sample(d, 1, 0, nominal.n_chutes))
    assert type(params.init.equilibrium) is bool


def test_the_documented_errors_are_the_errors(tmp_path):
    """Each message of docs/dispersion-files.md's error list is the loader's for a file
    made to provoke it (the file name d.toml)."""
    import re
    text = (CASES.parent / "docs" / "dispersion-files.md").read_text()
    block = text.split("## Errors", 1)[1]
    documented = re.search(r"```\n(.*?)```", block, re.S).group(1).splitlines()
    files = {
        "lognormal takes": '["init.h"]\ndist = "lognormal"\nmedian = "1000 ft"\n'
                           'mean = "1100 ft"\nsigma = 0.1',
        "mode = 0.95": '["chute.CA"]\ndist = "triangular"\nlow = 0.8\nmode = 0.95\n'
                       'high = 0.9',
        "p = 1.5": '["init.equilibrium"]\ndist = "bernoulli"\np = 1.5',
        '"bernoulli": capsule.mass': '["capsule.mass"]\ndist = "bernoulli"\np = 0.5',
        '"uniform": init.equilibrium': '["init.equilibrium"]\ndist = "uniform"\nlow = 0\n'
                                       'high = 1',
        "rho = 1.0": NORMALS + '[[correlation]]\npair = ["windfield.n", "windfield.e"]\n'
                               'rho = 1.0',
        "only normal": NORMALS + '[[correlation]]\npair = ["windfield.n", "init.h"]\n'
                                 'rho = 0.5',
        "already correlated": NORMALS + '[[correlation]]\npair = ["windfield.n", '
                              '"windfield.e"]\nrho = 0.5\n[[correlation]]\n'
                              'pair = ["windfield.d", "windfield.n"]\nrho = 0.5',
    }
    for marker, body in files.items():
        line, = [x for x in documented if marker in x]
        path = tmp_path / "d.toml"
        path.write_text(body)
        with pytest.raises(DispersionError) as info:
            load_dispersions(path)
        assert str(info.value) == line.replace("d.toml", str(path), 1), marker


N_DRAWS = 10_000
NEW_KINDS = """
["init.v_n"]
dist = "uniform"
low = "-2 m/s"
high = "3 m/s"
["init.v_e"]
dist = "triangular"
low = "-1 m/s"
mode = "0.5 m/s"
high = "4 m/s"
["init.v_d"]
dist = "truncnormal"
mean = "10 m/s"
std = "2 m/s"
low = "9 m/s"
high = "15 m/s"
["init.h"]
dist = "lognormal"
median = "1000 m"
sigma = 0.25
["capsule.mass"]
dist = "lognormal"
mean = "9000 kg"
sigma = 0.1
["init.equilibrium"]
dist = "bernoulli"
p = 0.25
"""


@pytest.fixture(scope="module")
def new_kinds(tmp_path_factory):
    """10,000 runs of the new distributions (seed 5): the dispersions and the draws
    by key."""
    path = tmp_path_factory.mktemp("kinds") / "d.toml"
    path.write_text(NEW_KINDS)
    d = load_dispersions(path)
    rows = [sample(d, 5, run, 2) for run in range(N_DRAWS)]
    return d, {key: np.array([row[key] for row in rows]) for key in rows[0]}


def mean_and_variance_match(x, mean, variance, k=5.0):
    """The sample mean within k standard errors sqrt(variance / n) of ``mean``, and the
    sample variance within k standard errors of ``variance``: the standard error of a
    sample variance is sqrt((m4 - m2²) / n), m4 the fourth central moment (of the sample,
    for want of the distribution's: its error is of a higher order)."""
    n = len(x)
    m2 = np.mean((x - x.mean()) ** 2)
    m4 = np.mean((x - x.mean()) ** 4)
    assert abs(x.mean() - mean) < k * math.sqrt(variance / n), (x.mean(), mean)
    assert abs(x.var(ddof=1) - variance) < k * math.sqrt((m4 - m2**2) / n), (x.var(), variance)


def test_uniform_and_triangular_moments(new_kinds):
    """Uniform on [a, b): mean (a + b)/2, variance (b − a)²/12. Triangular (a, c, b):
    mean (a + b + c)/3, variance (a² + b² + c² − ab − ac − bc)/18. Within the support."""
    _, x = new_kinds
    a, b = -2.0, 3.0
    mean_and_variance_match(x["init.v_n"], (a + b) / 2, (b - a) ** 2 / 12)
    assert a <= x["init.v_n"].min() and x["init.v_n"].max() < b
    a, c, b = -1.0, 0.5, 4.0
    mean_and_variance_match(x["init.v_e"], (a + b + c) / 3,
                            (a * a + b * b + c * c - a * b - a * c - b * c) / 18)
    assert a <= x["init.v_e"].min() and x["init.v_e"].max() <= b
    # the mode: more draws in the bin around c than in bins of the same width at the ends
    counts, _ = np.histogram(x["init.v_e"], bins=[a, a + 0.5, c - 0.25, c + 0.25, b - 0.5, b])
    assert counts[2] > counts[0] and counts[2] > counts[4]


def test_truncnormal_moments_against_the_closed_form(new_kinds):
    """N(10, 2²) truncated to [9, 15]: with α = (a − μ)/σ, β = (b − μ)/σ,
    Z = Φ(β) − Φ(α), the mean is μ + σ (φ(α) − φ(β))/Z and the variance
    σ² [1 + (α φ(α) − β φ(β))/Z − ((φ(α) − φ(β))/Z)²]."""
    _, x = new_kinds
    mu, sigma, a, b = 10.0, 2.0, 9.0, 15.0
    alpha, beta = (a - mu) / sigma, (b - mu) / sigma
    phi, Phi = stats.norm.pdf, stats.norm.cdf
    z = Phi(beta) - Phi(alpha)
    mean = mu + sigma * (phi(alpha) - phi(beta)) / z
    variance = sigma**2 * (1 + (alpha * phi(alpha) - beta * phi(beta)) / z
                           - ((phi(alpha) - phi(beta)) / z) ** 2)
    assert mean == pytest.approx(10.9764, abs=1e-4)     # the cut left tail moves it up
    mean_and_variance_match(x["init.v_d"], mean, variance)
    assert a <= x["init.v_d"].min() and x["init.v_d"].max() <= b


def test_lognormal_by_median_and_by_mean(new_kinds):
    """By its median M and sigma: the sample median within 5 standard errors
    M σ sqrt(π / (2n)) (1 / (2 f(M) sqrt(n)), f the density), ln X's mean ln M within
    5 σ/√n and its variance σ² within 5 σ² sqrt(2/(n − 1)). By its mean m: the sample
    mean within 5 standard errors of m, the variance (e^{σ²} − 1) m², and the median
    m e^{−σ²/2}."""
    d, x = new_kinds
    n = N_DRAWS
    h, sigma = x["init.h"], 0.25
    assert abs(np.median(h) - 1000.0) < 5 * 1000.0 * sigma * math.sqrt(math.pi / (2 * n))
    log = np.log(h)
    assert abs(log.mean() - math.log(1000.0)) < 5 * sigma / math.sqrt(n)
    assert abs(log.var(ddof=1) - sigma**2) < 5 * sigma**2 * math.sqrt(2 / (n - 1))
    m, sigma = x["capsule.mass"], 0.1
    mean_and_variance_match(m, 9000.0, (math.exp(sigma**2) - 1) * 9000.0**2)
    by_key = {e.key: e for e in d}
    assert by_key["capsule.mass"].args["median"] == pytest.approx(9000.0 * math.exp(-0.005),
                                                                  rel=1e-15)
    median = 9000.0 * math.exp(-sigma**2 / 2)
    assert abs(np.median(m) - median) < 5 * median * sigma * math.sqrt(math.pi / (2 * n))
    assert h.min() > 0 and m.min() > 0


def test_bernoulli_is_a_flag_with_probability_p(new_kinds, tmp_path):
    """p = 0.25: the share of true within 4 standard errors sqrt(p(1 − p)/n); the draws
    are Booleans and reach the parameter as one."""
    _, x = new_kinds
    flags = x["init.equilibrium"]
    assert flags.dtype == bool
    p, n = 0.25, N_DRAWS
    assert abs(flags.mean() - p) < 4 * math.sqrt(p * (1 - p) / n)
    nominal = load_case(CASES / "case01_constant_density.toml").params
    d = load_dispersions(write(tmp_path, '["init.equilibrium"]\ndist = "bernoulli"\np = 0.5'))
    seen = set()
    for run in range(20):
        drawn = sample(d, 1, run, nominal.n_chutes)
        value = apply(nominal, d, drawn).init.equilibrium
        assert type(value) is bool and value is drawn["init.equilibrium"]
        seen.add(value)
    assert seen == {True, False}
    for p, expected in [(0, False), (1, True)]:
        d = load_dispersions(write(tmp_path, f'["init.equilibrium"]\ndist = "bernoulli"\np = {p}'))
        assert {sample(d, 2, run, 2)["init.equilibrium"] for run in range(50)} == {expected}


CORRELATED = """
["windfield.n"]
dist = "normal"
mean = "3 m/s"
std = "2 m/s"
["capsule.mass"]
dist = "normal"
mean = "9000 kg"
std = "300 kg"
["init.h"]
dist = "uniform"
low = "900 m"
high = "1100 m"
["windfield.e"]
dist = "normal"
mean = "-1 m/s"
std = "0.5 m/s"
["chute.CA"]
dist = "normal"
mean = 0.85
std = 0.02

[[correlation]]
pair = ["windfield.e", "windfield.n"]     # the second of the file first: order is free
rho = 0.6

[[correlation]]
pair = ["capsule.mass", "chute.CA"]
rho = -0.3
"""


def test_correlated_pairs(tmp_path):
    """Over 10,000 runs each pair's sample correlation is its rho within 5 standard
    errors (1 − rho²)/√n, each marginal keeps its mean (5 σ/√n) and std
    (5/√(2n) relative), and keys of different pairs, or none, stay uncorrelated
    (|r| < 5/√n)."""
    d = load_dispersions(write(tmp_path, CORRELATED))
    rows = [sample(d, 9, run, 2) for run in range(N_DRAWS)]
    x = {key: np.array([row[key] for row in rows]) for key in rows[0]}
    n = N_DRAWS
    for (a, b), rho in [(("windfield.n", "windfield.e"), 0.6),
                        (("capsule.mass", "chute.CA"), -0.3)]:
        r = np.corrcoef(x[a], x[b])[0, 1]
        assert abs(r - rho) < 5 * (1 - rho**2) / math.sqrt(n), (a, b, r)
    for key, mean, std in [("windfield.n", 3.0, 2.0), ("windfield.e", -1.0, 0.5),
                           ("capsule.mass", 9000.0, 300.0), ("chute.CA", 0.85, 0.02)]:
        assert abs(x[key].mean() - mean) < 5 * std / math.sqrt(n), key
        assert abs(x[key].std(ddof=1) / std - 1) < 5 / math.sqrt(2 * n), key
    for a, b in [("windfield.n", "capsule.mass"), ("windfield.e", "chute.CA"),
                 ("init.h", "windfield.e")]:
        assert abs(np.corrcoef(x[a], x[b])[0, 1]) < 5 / math.sqrt(n), (a, b)


def test_the_correlated_stream(tmp_path):
    """Each key draws at its place in file order from default_rng([seed, run]); the
    second key of a pair takes mean + std (rho Z1 + sqrt(1 − rho²) Z2); a key outside
    any pair draws as it does without correlations."""
    d = load_dispersions(write(tmp_path, CORRELATED))
    drawn = sample(d, 4, 17, 2)
    rng = np.random.default_rng([4, 17])
    z_n, z_m = rng.standard_normal(), rng.standard_normal()
    h = rng.uniform(900.0, 1100.0)
    z_e, z_ca = rng.standard_normal(), rng.standard_normal()
    assert drawn == {
        "windfield.n": 3.0 + 2.0 * z_n,
        "capsule.mass": 9000.0 + 300.0 * z_m,
        "init.h": h,
        "windfield.e": -1.0 + 0.5 * (0.6 * z_n + math.sqrt(1 - 0.36) * z_e),
        "chute.CA": 0.85 + 0.02 * (-0.3 * z_m + math.sqrt(1 - 0.09) * z_ca)}
    uncorrelated = load_dispersions(write(tmp_path, CORRELATED.split("[[correlation]]")[0]))
    plain = sample(uncorrelated, 4, 17, 2)
    assert plain["init.h"] == h and plain["windfield.n"] == pytest.approx(3.0 + 2.0 * z_n,
                                                                          rel=1e-15)
    again = [sample(d, 4, run, 2) for run in reversed(range(30))][::-1]
    assert again[17] == drawn           # the run's inputs do not depend on the others


def test_the_new_kinds_load(tmp_path):
    d = {x.key: x for x in load_dispersions(write(tmp_path, NEW_KINDS))}
    assert d["init.v_e"].args == {"low": -1.0, "mode": 0.5, "high": 4.0}
    assert d["init.equilibrium"].args == {"p": 0.25} and d["init.equilibrium"].unit == "1"
    assert d["init.h"].args == {"median": 1000.0, "sigma": 0.25}
    assert d["init.v_d"].unit == "m/s"
    # quantities in any unit of the key's dimension
    d = load_dispersions(write(tmp_path, '["capsule.mass"]\ndist = "triangular"\n'
                                         'low = "19000 lb"\nmode = "20000 lb"\nhigh = "22000 lb"'))
    assert d[0].args == pytest.approx({"low": 19000 * LBM, "mode": 20000 * LBM,
                                       "high": 22000 * LBM})
