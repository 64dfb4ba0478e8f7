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
