"""The parafmu command line, called as a user would (in-process main)."""

import json

import numpy as np
import pytest

from parafmu.app.cli import main

from conftest import CASES


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_modes_json(capsys):
    code, out, _ = run(capsys, "modes", str(CASES / "case07_flyout.toml"), "--json")
    data = json.loads(out)
    assert code == 0 and data["kind"] == "flyout"
    scissors = [m for m in data["table"] if m["mode"] == "scissors"]
    assert scissors and scissors[0]["omega_n [rad/s]"] == pytest.approx(1.3165, abs=5e-4)


def test_trim_table_in_report_units(capsys):
    code, out, _ = run(capsys, "trim", str(CASES / "case01_constant_density.toml"))
    assert code == 0 and "ft/s" in out and "34.1927" in out


def test_linearize_writes_the_model(capsys, tmp_path):
    target = tmp_path / "lin.npz"
    code, out, _ = run(capsys, "linearize", str(CASES / "case07_flyout.toml"), "--out", str(target))
    data = np.load(target)
    assert code == 0 and data["A"].shape == (18, 18) and data["B"].shape == (18, 3)
    assert list(data["inputs"]) == ["wind_n", "wind_e", "wind_d"]


def test_sweep_reports_the_neutral_value(capsys, tmp_path):
    code, out, _ = run(capsys, "sweep", str(CASES / "case06a_pendulum_undamped.toml"),
                       "--values=-0.1:0.3:3", "--json", "--figure", str(tmp_path / "s.png"))
    data = json.loads(out)
    assert code == 0 and abs(data["neutral_CN_alphadot"]) < 1e-9
    assert (tmp_path / "s.png").exists()


def test_bad_case_file_is_a_clear_error(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[meta]\nid = "x"\n[run]\nstop_time = "1 s"\nstep = "0.1 s"\n[chute]\narea = "-1 m**2"\n')
    code, out, err = run(capsys, "run", str(bad))
    assert code == 2 and "bad.toml: [chute] area = -1 m**2: must be >= 0 m**2" in err


def test_margins_json(capsys):
    code, out, _ = run(capsys, "margins", str(CASES / "case06b_pendulum_damped.toml"), "--json")
    rows = {r["margin"]: r["value"] for r in json.loads(out)["table"]}
    assert code == 0
    assert rows["phase margin"] == pytest.approx(70.04, abs=0.01)
    assert rows["delay margin (tolerable aerodynamic lag)"] == pytest.approx(0.2691, abs=1e-4)


# -- errors that help: one line, exit status 2, said before any run ---------------------

def one_line_error(code, err):
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    return err.strip()


def no_reference_case(tmp_path, chutes=2):
    path = tmp_path / f"plain{chutes}.toml"
    path.write_text(f'[meta]\nid = "plain"\n[system]\nchutes = {chutes}\n'
                    '[run]\nstop_time = "1 s"\nstep = "0.1 s"\n')
    return path


def test_verify_of_a_case_without_reference_says_so(capsys, tmp_path):
    case = no_reference_case(tmp_path)
    err = one_line_error(*run(capsys, "verify", str(case), "--report", str(tmp_path))[::2])
    assert err == (f"parafmu verify: error: {case}: no kind and compare in a [reference] "
                   "table: parafmu verify compares a case with its analytic reference (see "
                   "cases/case01_constant_density.toml), or runs a system with none for its "
                   'figures (kind = "none", see cases/case12_three_mains_reefed.toml); run '
                   f"this case with parafmu run {case}")


def test_a_case_with_more_chutes_than_the_fmu_says_which_to_build(capsys, tmp_path, fmu):
    err = one_line_error(*run(capsys, "run", str(no_reference_case(tmp_path, 3)),
                              "--fmu", str(fmu), "--csv", str(tmp_path / "x.csv"))[::2])
    assert f"plain has 3 parachutes but the FMU {fmu} is built for 2 parachutes: " \
           "parafmu build --chutes 3" in err
    assert not (tmp_path / "x.csv").exists()
    # verify checks it too, before running anything
    text = (CASES / "case01_constant_density.toml").read_text().replace("chutes = 2", "chutes = 3")
    (tmp_path / "three.toml").write_text(text)
    err = one_line_error(*run(capsys, "verify", str(tmp_path / "three.toml"), "--fmu", str(fmu),
                              "--report", str(tmp_path / "r"))[::2])
    assert "built for 2 parachutes: parafmu build --chutes 3" in err


def test_csv_into_a_missing_folder_fails_before_the_run(capsys, tmp_path):
    missing = tmp_path / "no" / "such"
    # the FMU named does not exist either: the folder is checked first, before any run
    err = one_line_error(*run(capsys, "run", str(no_reference_case(tmp_path)), "--fmu",
                              str(tmp_path / "none.fmu"), "--csv", str(missing / "out.csv"))[::2])
    assert err == (f"parafmu run: error: --csv {missing / 'out.csv'}: the folder {missing}/ "
                   f"does not exist (create it first: mkdir -p {missing})")


def test_a_missing_fmu_is_named(capsys, tmp_path):
    err = one_line_error(*run(capsys, "run", str(no_reference_case(tmp_path)), "--fmu",
                              str(tmp_path / "none.fmu"), "--csv", str(tmp_path / "o.csv"))[::2])
    assert err == f"parafmu run: error: FMU {tmp_path / 'none.fmu'}: no such file (build one: " \
                  "parafmu build)"


def test_unknown_columns_are_listed_with_hints(capsys, tmp_path, fmu):
    err = one_line_error(*run(capsys, "run", str(no_reference_case(tmp_path)), "--fmu", str(fmu),
                              "--columns", "h,hh,capsule.vd,chute[3].flyout")[::2])
    assert err.startswith("parafmu run: error: unknown output names: 'hh' (did you mean 'h'?), "
                          "'capsule.vd' (did you mean 'capsule.v_d' or 'capsule.v_n'?), "
                          "'chute[3].flyout' (did you mean 'chute[2].flyout' or "
                          "'chute[1].flyout'?); the FMU's outputs are h, q, rho, ")
    assert "chute[1..2].flyout" in err and "(time is always the first column)" in err


@pytest.mark.parametrize("interval, text", [
    ("0.15", "output interval = 0.15 s is not a multiple of the communication step 0.1 s"),
    ("-1", "output interval = -1.0 s: accepted a positive multiple"),
    ("0", "output interval = 0.0 s: accepted a positive multiple"),
])
def test_interval_must_be_a_multiple_of_the_step(capsys, tmp_path, interval, text):
    err = one_line_error(*run(capsys, "run", str(no_reference_case(tmp_path)),
                              "--interval", interval)[::2])
    assert text in err and "([run] step = 0.1 s), e.g. 0.1, 0.2, 0.5, 1 s" in err


@pytest.mark.parametrize("values, text", [
    ("1:2", "--values '1:2': 2 parts separated by ':'"),
    ("a:b:3", "--values 'a:b:3': FROM and TO must be numbers"),
    ("0:1:1.5", "--values '0:1:1.5': COUNT = '1.5' must be a whole number >= 1"),
    ("0:1:0", "--values '0:1:0': COUNT = '0' must be a whole number >= 1"),
])
def test_sweep_values_errors_say_the_form(capsys, values, text):
    err = one_line_error(*run(capsys, "sweep", str(CASES / "case06a_pendulum_undamped.toml"),
                              f"--values={values}")[::2])
    assert err == (f"parafmu sweep: error: {text}; accepted FROM:TO:COUNT, two numbers and a "
                   "whole number of values >= 1, e.g. --values=-0.2:0.4:13 (13 values from "
                   "-0.2 to 0.4)")


@pytest.mark.parametrize("values, zero_at", [("-0.2:0.4:13", 4), ("-1:1:11", 5),
                                             ("-0.3:0.1:5", 3)])
def test_sweep_grid_has_its_zero_exactly(values, zero_at):
    """A grid through zero holds 0.0 itself, not the rounding linspace leaves there
    (2.8e-17 for -0.2:0.4:13, printed as such in the sweep table); the other points
    are linspace's."""
    from parafmu.linearize.cli import sweep_values

    start, stop, count = (float(v) for v in values.split(":"))
    grid, plain = sweep_values(values), np.linspace(start, stop, int(count))
    assert grid[zero_at] == 0.0 and abs(plain[zero_at]) < 1e-15
    assert np.array_equal(np.delete(grid, zero_at), np.delete(plain, zero_at))


def test_a_missing_case_file_is_one_line(capsys, tmp_path):
    err = one_line_error(*run(capsys, "run", str(tmp_path / "nope.toml"))[::2])
    assert err.startswith(f"parafmu run: error: {tmp_path / 'nope.toml'}: ")
    assert "No such file or directory" in err


def test_a_ground_above_the_start_is_refused_by_name(capsys, tmp_path):
    path = tmp_path / "high.toml"
    path.write_text('[meta]\nid = "high"\n[init]\nh = "300 m"\n[ground]\naltitude = "400 m"\n'
                    '[run]\nstop_time = "1 s"\nstep = "0.1 s"\n')
    err = one_line_error(*run(capsys, "run", str(path))[::2])
    assert err == (f"parafmu run: error: {path}: [ground] altitude = 400 m: not accepted: a "
                   "finite number below init.h = 300 [m]: the capsule starts above the ground")
