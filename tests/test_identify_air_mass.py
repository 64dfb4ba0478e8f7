"""Issue 12's air-mass proof: the case-6 drop (geometric aerodynamics at fixed q) with
each canopy's added air, V_A = V_N = 3000 m3 (m_N = 3170 kg, twenty times the canopy's
own mass), identified with C_N_alpha, C_N_alphadot and C_A.

In one drop swinging to 13 deg the added volume is nearly one parameter with C_N_alpha
(both set the frequency: omega^2 ~ C_N_alpha / (m + m_N) for small swings) and less so
with C_N_alphadot; a second drop swinging to 41 deg, where the pendulum's nonlinearity
weighs aerodynamic stiffness and inertia differently, separates them. Truth through the
built FMU, the model identified the direct one."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from parafmu.identify import identify, identify_tests, read_noise
from parafmu.identify.experiments import joined
from parafmu.identify.synthetic import add_noise, truth_run
from parafmu.model import load_case

EXAMPLES = Path(__file__).resolve().parents[1] / "identify" / "examples"
FREE = ["chute.CN_alpha", "chute.CN_alphadot", "chute.CA", "chute.added_volume_normal"]
TRUTH = np.array([0.85, 0.304, 0.85, 3000.0])
AIR = {f"chute[{i}].{name}": 3000.0 for i in (1, 2)
       for name in ("added_volume_normal", "added_volume_axial")}


def _drop(rate):
    case = load_case(EXAMPLES / "drop06_pendulum.toml")
    values = AIR | {f"chute[{i}].init_flyout_rate": rate for i in (1, 2)}
    return dataclasses.replace(case, params=case.params.with_values(values))


SEEDS = range(5)


@pytest.fixture(scope="module")
def drops(fmu):
    """(case, truth run, [the test of each seed]) of the 13 and the 41 deg drop."""
    sensors = read_noise(EXAMPLES / "noise_drop06.toml")
    out = []
    for k, rate in enumerate((0.2, 0.62)):
        case = _drop(rate)
        run = truth_run(case, fmu)
        out.append((case, run, [add_noise(run, sensors, case.step,
                                          np.random.default_rng(100 * seed + k))
                                for seed in SEEDS]))
    return out


def _honest(z):
    """Errors in units of their bounds over the seeds: none beyond 3.5 (one in 2000 of a
    normal variable) and an RMS near 1."""
    z = np.asarray(z)
    rms = np.sqrt(np.mean(z ** 2))
    assert np.max(np.abs(z)) < 3.5 and 0.5 < rms < 2.0, z


def test_the_two_swings(drops):
    (_, small, _), (_, large, _) = drops
    # measured 13.11 and 40.90 deg
    assert np.degrees(small["chute[1].flyout"].max()) == pytest.approx(13.1, abs=0.1)
    assert np.degrees(large["chute[1].flyout"].max()) == pytest.approx(40.9, abs=0.1)


def test_one_drop_entangles_the_added_volume_with_the_normal_force(drops):
    case, _, tests = drops[0]
    z = []
    for test in tests:
        est = identify(test, case, FREE, start="case")
        assert est.converged
        rho = est.correlation
        # measured over 8 seeds: rho(C_N_alphadot, V_N) +0.57 .. +0.58,
        # rho(C_N_alpha, V_N) +0.972 .. +0.975
        assert 0.5 < rho[1, 3] < 0.65 and rho[0, 3] > 0.96
        assert any("chute.CN_alpha and chute.added_volume_normal are not separately "
                   "identifiable" in w for w in est.warnings), est.warnings
        z.append((est.values - TRUTH) / est.std)
    _honest(z)


def test_two_drops_with_different_swings_separate_them(drops):
    """Measured over 8 seeds: largest |correlation| 0.91 .. 0.93, the bounds of C_N_alpha
    and V_N 6 times smaller than one drop's, C_N_alphadot's 3.3, C_A's 2.3."""
    (small_case, _, smalls), (large_case, _, larges) = drops
    z = []
    for small, large in zip(smalls, larges):
        one = identify(small, small_case, FREE, start="case")
        both = identify_tests([small, large], [small_case, large_case], FREE)
        assert both.converged and both.names == FREE
        assert not [w for w in both.warnings if "identifiable" in w], both.warnings
        assert np.all(np.abs(both.correlation[np.triu_indices(4, 1)]) < 0.94)
        assert np.all(np.abs(both.values - TRUTH) < 0.02 * TRUTH)
        shrink = one.std / both.std
        assert np.all(shrink > 2.0) and shrink[0] > 5.0 and shrink[3] > 5.0, shrink
        z.append((both.values - TRUTH) / both.std)
        # each test's signals keep their own noise estimate, named k:signal
        assert both.noise_std["1:capsule.a_d"] == pytest.approx(0.05, rel=0.1)
        assert both.noise_std["2:chute[1].r_e"] == pytest.approx(0.5, rel=0.1)
        assert set(joined([small, large]).names) == set(both.residual_rms)
    _honest(z)


def test_a_flights_own_parameters_get_one_copy_per_test(drops):
    (small_case, _, smalls), (large_case, _, larges) = drops
    est = identify_tests([smalls[0], larges[0]], [small_case, large_case],
                         ["chute.CA", "bias.capsule.a_d", "init.v_e"], max_iterations=5)
    assert est.names == ["chute.CA", "bias.capsule.a_d@1", "bias.capsule.a_d@2",
                         "init.v_e@1", "init.v_e@2"]
    from parafmu.identify.experiments import per_test
    assert [n for n in ("chute.CN_alpha", "chute[2].init_flyout", "windfield.e",
                        "windfield.profile[3].e", "atmosphere.rho0", "capsule.mass",
                        "aero.q_fixed") if per_test(n)] == [
        "chute[2].init_flyout", "windfield.e", "windfield.profile[3].e", "atmosphere.rho0"]
    with pytest.raises(ValueError, match="2 tests and 1 cases"):
        identify_tests([smalls[0], larges[0]], [small_case], ["chute.CA"])


@pytest.mark.slow   # two identifications of two tests and a report: 7-9 s
def test_cli_identifies_several_tests(drops, tmp_path, capsys):
    import json
    import tomllib

    from parafmu.app.cli import main
    from parafmu.identify import write_test
    paths = []
    for k, (case, _, tests) in enumerate(drops):
        # each drop's case file: the example's with the air and that drop's swing rate
        text = (EXAMPLES / "drop06_pendulum.toml").read_text()
        rate = case.params.chutes[0].init_flyout_rate
        text = text.replace('init_flyout_rate = "1.43 rad/s"',
                            f'init_flyout_rate = "{rate!r} rad/s"\n'
                            'added_volume_normal = "3000 m**3"\n'
                            'added_volume_axial = "3000 m**3"')
        assert tomllib.loads(text)["chute"]["added_volume_normal"] == "3000 m**3"
        (tmp_path / f"case{k}.toml").write_text(text)
        write_test(tests[0], tmp_path / f"drop{k}.csv")
        paths.append((tmp_path / f"drop{k}.csv", tmp_path / f"case{k}.toml"))
    (t1, c1), (t2, c2) = paths
    free = ",".join(FREE)
    assert main(["identify", str(t1), str(t2), "--case", str(c1), "--case", str(c2),
                 "--free", free, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["names"] == FREE and out["converged"] is True
    got = np.array([out["estimates"][n]["value"] for n in FREE])
    assert np.all(np.abs(got / TRUTH - 1) < 0.02)
    assert set(out["residual_rms"]) >= {"1:capsule.v_e", "2:capsule.v_e"}
    assert main(["identify", str(t1), str(t2), "--case", str(c1), "--case", str(c2),
                 "--free", free, "--report", str(tmp_path / "rep")]) == 0
    assert "drop06 + drop06: output error, converged" in capsys.readouterr().out
    assert (tmp_path / "rep" / "histories.png").stat().st_size > 10_000
    assert main(["identify", str(t1), str(t2), "--case", str(c1), "--case", str(c1),
                 "--case", str(c2), "--free", free]) == 2
    assert "--case given 3 times for 2 tests" in capsys.readouterr().err
