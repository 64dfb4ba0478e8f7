"""``parafmu simulate-test`` and ``parafmu identify``: the JSON's shape, and bad inputs
refused in one line naming what is wrong (exit status 2)."""

import json
from pathlib import Path

import numpy as np
import pytest

from parafmu.app.cli import main
from parafmu.identify import TestData, read_test, write_test

from conftest import mode, umask

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "identify" / "examples" / "drop06_pendulum.toml"
NOISE = ROOT / "identify" / "examples" / "noise_drop06.toml"
FREE = "chute.CN_alpha,chute.CN_alphadot,chute.CA"


@pytest.fixture(scope="module")
def test_csv(fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "test.csv"
    with umask(0o022):
        assert main(["simulate-test", str(CASE), "--noise", str(NOISE), "--seed", "4",
                     "--fmu", str(fmu), "--out", str(out)]) == 0
    return out


def test_simulate_test_csv_is_readable_by_others_under_umask_022(test_csv):
    assert mode(test_csv) == 0o644
    assert [p.name for p in test_csv.parent.iterdir()] == ["test.csv"]   # no temporary


def test_simulate_test_writes_each_sensor_at_its_rate(test_csv):
    test = read_test(test_csv, 2)
    assert len(test.time) == 2251 and test.time[-1] == pytest.approx(45.0)
    assert np.isfinite(test.signals["capsule.a_d"]).sum() == 2251    # 50 Hz
    assert np.isfinite(test.signals["capsule.v_e"]).sum() == 451     # 10 Hz
    assert np.isnan(test.signals["chute[1].r_e"][1])


def test_identify_json_has_the_issue_shape(test_csv, capsys):
    assert main(["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"estimates", "correlation", "names", "residual_rms", "iterations",
                        "converged"}
    assert out["names"] == FREE.split(",") and out["converged"] is True
    assert set(out["estimates"]["chute.CN_alpha"]) == {"value", "std", "unit"}
    assert out["estimates"]["chute.CN_alpha"]["unit"] == "1/rad"
    assert out["estimates"]["chute.CN_alphadot"]["value"] == pytest.approx(0.304, rel=0.02)
    assert np.array(out["correlation"]).shape == (3, 3)
    assert out["residual_rms"]["capsule.a_d"] == pytest.approx(0.05, rel=0.1)


def test_identify_report_and_table(test_csv, tmp_path, capsys):
    with umask(0o022):
        assert main(["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                     "--report", str(tmp_path / "rep")]) == 0
    text = capsys.readouterr().out
    assert "converged in" in text and "chute.CN_alphadot" in text
    names = sorted(p.name for p in (tmp_path / "rep").iterdir())
    assert names == ["convergence.png", "correlation.png", "histories.png", "residuals.png",
                     "summary.md"]
    # an ordinary folder of the user under umask 022, though written whole to a
    # temporary folder and renamed
    assert mode(tmp_path / "rep") == 0o755
    assert {mode(p) for p in (tmp_path / "rep").iterdir()} == {0o644}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]     # no temporary
    summary = (tmp_path / "rep" / "summary.md").read_text()
    assert "| `chute.CN_alpha` |" in summary
    # which definition the C_N_alphadot belongs to (the case's: the geometric angle)
    says = 'aero.angle = "geometric", aero.alphadot = "axis_rate": C_N_alphadot multiplies'
    assert f"C_N_alphadot: {says}" in text and f"C_Nα̇: {says}" in summary


def test_equation_error_report_and_test_csv_under_umask_077_are_private(fmu, tmp_path,
                                                                        capsys):
    """--method ee --report: equation error has no iterations to draw (its history is
    empty); the report is written all the same. Under umask 077: simulate-test's CSV
    0600, the report folder 0700 and its files 0600; an earlier report replaced."""
    case = tmp_path / "short.toml"
    case.write_text(CASE.read_text().replace('stop_time = "45 s"', 'stop_time = "2 s"'))
    out, report = tmp_path / "short.csv", tmp_path / "rep"
    report.mkdir()
    (report / "old.md").write_text("an earlier report")
    with umask(0o077):
        assert main(["simulate-test", str(case), "--noise", str(NOISE), "--seed", "4",
                     "--fmu", str(fmu), "--out", str(out)]) == 0
        assert main(["identify", str(out), "--case", str(case), "--free", FREE,
                     "--method", "ee", "--report", str(report)]) == 0
    assert "equation error" in capsys.readouterr().out
    assert mode(out) == 0o600 and read_test(out, 2).time[-1] == pytest.approx(2.0)
    assert mode(report) == 0o700
    assert sorted(p.name for p in report.iterdir()) == [
        "convergence.png", "correlation.png", "histories.png", "residuals.png", "summary.md"]
    assert {mode(p) for p in report.iterdir()} == {0o600}
    assert "equation-error least squares" in (report / "summary.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep", "short.csv", "short.toml"]


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err


def test_unknown_free_parameter_is_named(test_csv, capsys):
    err = _error(capsys, ["identify", str(test_csv), "--case", str(CASE), "--free",
                          "chute.CN_alpah"])
    assert err.startswith("parafmu identify: error: free parameter chute.CN_alpah: not a "
                          "real parameter") and "chute[1..2].X" in err


def test_bias_of_an_unmeasured_signal_is_refused(test_csv, capsys):
    err = _error(capsys, ["identify", str(test_csv), "--case", str(CASE), "--free",
                          "bias.chute[1].tension"])
    assert "'chute[1].tension' is not a measured signal" in err


def test_missing_time_column_and_unknown_column(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t [s],capsule.v_e [m/s]\n0,1\n0.1,2\n")
    err = _error(capsys, ["identify", str(bad), "--case", str(CASE), "--free", FREE])
    assert "column t: not an output" in err
    bad.write_text("capsule.v_e [m/s]\n1\n2\n")
    err = _error(capsys, ["identify", str(bad), "--case", str(CASE), "--free", FREE])
    assert "no time column" in err
    bad.write_text("time [s],capsule.v_e [kg]\n0,1\n0.1,2\n")
    err = _error(capsys, ["identify", str(bad), "--case", str(CASE), "--free", FREE])
    assert "column capsule.v_e" in err and "kg is not a unit of a speed" in err


def test_bad_noise_files(tmp_path, capsys):
    noise = tmp_path / "noise.toml"
    for text, said in [
        ('["capsule.v_x"]\nsigma = "0.1 m/s"\nrate = "10 Hz"\n', "not an output"),
        ('["capsule.v_e"]\nsigma = "0.1 m"\nrate = "10 Hz"\n', "sigma"),
        ('["capsule.v_e"]\nsigma = "0.1 m/s"\n', "rate is required"),
        ('["capsule.v_e"]\nsigma = "0.1 m/s"\nrate = "7 Hz"\n', "whole number of the case's step"),
        ('["capsule.v_e"]\nsigma = "-1 m/s"\nrate = "10 Hz"\n', "must be >= 0"),
        ('["capsule.v_e"]\nsigma = "0.1 m/s"\nrate = "10 Hz"\nnoise = 1\n', "unknown key"),
        ("not toml [", "not a TOML noise file"),
    ]:
        noise.write_text(text)
        err = _error(capsys, ["simulate-test", str(CASE), "--noise", str(noise), "--seed",
                              "1", "--out", str(tmp_path / "t.csv")])
        assert err.startswith("parafmu simulate-test: error: ") and said in err, (text, err)
        assert not (tmp_path / "t.csv").exists()


def test_csv_in_other_units_reads_as_si(tmp_path):
    path = tmp_path / "ft.csv"
    path.write_text("time [ms],capsule.v_e [ft/s],chute[1].flyout [deg]\n"
                    "0,10,\n100,20,90\n")
    test = read_test(path, 2)
    assert test.time.tolist() == [0.0, 0.1]
    assert test.signals["capsule.v_e"].tolist() == pytest.approx([3.048, 6.096], rel=1e-15)
    assert np.isnan(test.signals["chute[1].flyout"][0])
    assert test.signals["chute[1].flyout"][1] == pytest.approx(np.pi / 2, rel=1e-15)
    back = tmp_path / "si.csv"
    write_test(TestData(test.time, test.signals), back)
    again = read_test(back, 2)
    assert again.signals["capsule.v_e"].tolist() == test.signals["capsule.v_e"].tolist()


def test_bounds_option(test_csv, capsys):
    err = _error(capsys, ["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                          "--bounds", "chute.CA=0.5-1.2"])
    assert "--bounds 'chute.CA=0.5-1.2': accepted NAME=LOW:HIGH" in err
    err = _error(capsys, ["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                          "--bounds", "chute.CA=0.9:1.2"])
    assert "start value" in err and "outside its bounds 0.9 .. 1.2" in err
    err = _error(capsys, ["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                          "--bounds", "chute.CA=-1:1.2"])
    assert "bounds of chute.CA: (-1, 1.2) must lie within 0 .. 10" in err
    assert main(["identify", str(test_csv), "--case", str(CASE), "--free", FREE, "--json",
                 "--bounds", "chute.CN_alphadot=0.2:0.4"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0.2 < out["estimates"]["chute.CN_alphadot"]["value"] < 0.4


@pytest.mark.slow
def test_turbulence_option_says_which_bounds_it_prints(test_csv, capsys):
    """The case-6 drop identified as if flown through turbulence: its aerodynamics (at
    a fixed q, the angles from the geometry) do not see the air's motion, so the
    bounds with the turbulence's response are those without (measured: 1.05, 1.00 and
    0.97 of the coloured-residual ones, the sensors' noise taken from first
    differences; tests/test_identify_turbulence.py has the drop whose aerodynamics
    see the air)."""
    def std(extra):
        assert main(["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                     "--json", *extra]) == 0
        out = json.loads(capsys.readouterr().out)["estimates"]
        return np.array([out[n]["std"] for n in FREE.split(",")])
    ratio = std(["--turbulence", "2"]) / std([])
    assert np.allclose(ratio, 1.0, atol=0.1)
    assert main(["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                 "--turbulence", "0.33 ft/s"]) == 0
    assert "Dryden turbulence of sigma_w = 0.100584 m/s" in capsys.readouterr().out
    err = _error(capsys, ["identify", str(test_csv), "--case", str(CASE), "--free", FREE,
                          "--turbulence", "-1"])
    assert "--turbulence '-1': must be a finite speed >= 0" in err
