"""``parafmu run`` as a user meets it: a descent to the ground, units, columns, interval,
the plot, an early stop, and the Python API (:func:`parafmu.app.runner.run_case`).

The reference descent is case01's: constant density, canopies merged above the capsule
on rigid risers, an equilibrium start at the terminal speed V = sqrt(2 W / (rho S C_A)),
so the capsule falls at V from h0 and touches the ground at t = (h0 - h_ground) / V.
"""

import csv
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from parafmu.app.cli import main
from parafmu.app.runner import IncompleteRun, run_case
from parafmu.model.outputs import output_names

from conftest import CASES, mode, umask

# case01 in the report's units: weights [lbf], area [ft2], density [slug/ft3], h0 [ft]
WEIGHT = 20862.9 + 2 * 328.087
AREA = 2 * 10562.9
RHO = 2.05e-3
CA = 0.85
H0 = 5000.0
#: the terminal speed [ft/s], from the force balance W = rho V^2 / 2 S C_A
V_TERMINAL = math.sqrt(2 * WEIGHT / (RHO * AREA * CA))
#: exact unit factors (SI per report unit)
FT, LBF = 0.3048, 4.4482216152605
PSF = LBF / FT**2
SLUG_PER_FT3 = LBF / FT / FT**3


def descent_case(tmp_path, ground_ft=None, stop="200 s", name="descent.toml"):
    """case01 run on past the ground (its stop time 140 s ends before it)."""
    text = (CASES / "case01_constant_density.toml").read_text()
    text = text.replace('stop_time = "140 s"', f'stop_time = "{stop}"')
    if ground_ft is not None:
        text += f'\n[ground]\naltitude = "{ground_ft} ft"\n'
    path = tmp_path / name
    path.write_text(text)
    return path


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_terminal_speed_is_the_cases_stated_one():
    # the reference above against the case file's own 34.192733 ft/s
    assert V_TERMINAL == pytest.approx(34.192733, abs=1e-6)


def test_touchdown_ends_the_run_at_the_closed_form_time(capsys, tmp_path, fmu):
    out_csv = tmp_path / "d.csv"
    code, out, err = run(capsys, "run", descent_case(tmp_path, ground_ft=1000), "--fmu", fmu,
                         "--csv", out_csv, "--units", "report")
    assert code == 0 and err == ""
    expected = (H0 - 1000.0) / V_TERMINAL           # 116.98392 s
    header, data = read_csv(out_csv)
    assert header[:2] == ["time [s]", "h [ft]"]
    # the last row is the touchdown: at the ground, at the closed-form time
    assert data[-1, 0] == pytest.approx(expected, abs=1e-7)
    assert data[-1, 1] == pytest.approx(1000.0, abs=1e-6)
    assert data[-2, 0] == pytest.approx(116.9, abs=1e-9)   # the last 0.1 s point before
    # the summary: time, and each body's descent rate (V) and horizontal speed (0)
    assert f"touchdown at t = {expected:.6f} s" in out
    lines = {line.split()[0]: line.split() for line in out.splitlines() if line.startswith("  ")}
    for body in ("capsule", "chute[1]", "chute[2]"):
        assert float(lines[body][1]) == pytest.approx(V_TERMINAL, abs=1e-4)
        assert float(lines[body][2]) == 0.0
    assert float(lines["chute[1]"][3]) == 0.0 and "flyout angle [deg]" in out
    assert "descent rate [ft/s]" in out and "rows to t = 116.984 s" in out


def test_a_subprocess_run_touches_down_at_sea_level(tmp_path, fmu):
    out_csv = tmp_path / "sea.csv"
    done = subprocess.run([sys.executable, "-m", "parafmu.app.cli", "run",
                           str(descent_case(tmp_path)), "--fmu", str(fmu), "--csv", str(out_csv)],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path,
                          preexec_fn=lambda: os.umask(0o027))
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert mode(out_csv) == 0o640          # the child's umask, 027
    header, data = read_csv(out_csv)
    assert data[-1, 0] == pytest.approx(H0 / V_TERMINAL, abs=1e-7)     # 146.22990 s
    assert data[-1, 1] == pytest.approx(0.0, abs=1e-6) and header[1] == "h [m]"
    assert header[header.index("capsule.v_d [m/s]")]
    assert data[-1, header.index("capsule.v_d [m/s]")] == pytest.approx(V_TERMINAL * FT, rel=1e-9)
    assert f"touchdown at t = {H0 / V_TERMINAL:.6f} s" in done.stdout


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600)])
def test_the_csv_has_the_mode_the_umask_gives(capsys, tmp_path, fmu, mask, expected):
    """Written to a temporary file and renamed, the CSV is still an ordinary file of
    the user: 0666 less the umask, new or replacing an earlier one; no temporary left."""
    target = tmp_path / "out" / "d.csv"
    target.parent.mkdir()
    case = descent_case(tmp_path, stop="1 s")
    with umask(mask):
        assert run(capsys, "run", case, "--fmu", fmu, "--csv", target)[0] == 0
        assert mode(target) == expected
        target.chmod(0o640)
        assert run(capsys, "run", case, "--fmu", fmu, "--csv", target)[0] == 0
    assert mode(target) == expected
    assert [p.name for p in target.parent.iterdir()] == ["d.csv"]
    assert read_csv(target)[1][-1, 0] == pytest.approx(1.0)


def test_report_units_are_the_si_values_converted_exactly(capsys, tmp_path, fmu):
    case = descent_case(tmp_path, stop="2 s")
    si, report = tmp_path / "si.csv", tmp_path / "report.csv"
    assert run(capsys, "run", case, "--fmu", fmu, "--csv", si)[0] == 0
    assert run(capsys, "run", case, "--fmu", fmu, "--csv", report, "--units", "report")[0] == 0
    head_si, data_si = read_csv(si)
    head_rep, data_rep = read_csv(report)
    factors = {"s": 1.0, "m": FT, "m2": FT**2, "m/s": FT, "m/s2": FT, "N": LBF, "Pa": PSF,
               "kg/m3": SLUG_PER_FT3, "rad": math.pi / 180.0, "rad/s": math.pi / 180.0,
               "1": 1.0}
    names = {"s": "s", "m": "ft", "m2": "ft2", "m/s": "ft/s", "m/s2": "ft/s2", "N": "lbf",
             "Pa": "psf", "kg/m3": "slug/ft3", "rad": "deg", "rad/s": "deg/s", "1": "1"}
    assert len(head_si) == len(head_rep) == 1 + len(output_names(2))
    for k, (a, b) in enumerate(zip(head_si, head_rep)):
        name, unit = a[:-1].split(" [")
        assert b == f"{name} [{names[unit]}]"
        np.testing.assert_allclose(data_rep[:, k] * factors[unit], data_si[:, k],
                                   rtol=1e-14, atol=1e-300)
    # the numbers themselves: 5000 ft, 1.198 psf (the case's stated dynamic pressure);
    # the case loader's "5000 ft" is 1523.9999999999998 m, one ulp below 1524
    assert data_rep[0, 1] == pytest.approx(5000.0, rel=1e-15)
    assert data_si[0, 1] == pytest.approx(1524.0, rel=1e-15)
    assert data_rep[0, head_rep.index("q [psf]")] == pytest.approx(1.198, abs=5e-4)


def test_columns_and_interval_choose_what_is_written(capsys, tmp_path, fmu):
    target = tmp_path / "few.csv"
    code, out, _ = run(capsys, "run", descent_case(tmp_path, stop="2.5 s"), "--fmu", fmu,
                       "--csv", target, "--columns", "h,chute[2].tension", "--interval", "0.5")
    header, data = read_csv(target)
    assert code == 0 and header == ["time [s]", "h [m]", "chute[2].tension [N]"]
    np.testing.assert_allclose(data[:, 0], [0.0, 0.5, 1.0, 1.5, 2.0, 2.5], atol=1e-12)
    # falling at V: h = h0 - V t
    np.testing.assert_allclose(data[:, 1], (H0 - V_TERMINAL * data[:, 0]) * FT, rtol=1e-9)
    # a canopy of the merged pair holds its weight and half the capsule's against drag:
    # tension = W_capsule / 2 at terminal speed (the canopy's own weight and drag cancel it)
    assert data[-1, 2] == pytest.approx(20862.9 / 2 * LBF, rel=1e-6)


def test_plot_draws_the_main_histories(capsys, tmp_path, fmu):
    figure = tmp_path / "histories.png"
    code, out, _ = run(capsys, "run", descent_case(tmp_path, stop="3 s"), "--fmu", fmu,
                       "--csv", tmp_path / "p.csv", "--plot", figure)
    assert code == 0 and f"histories drawn in {figure}" in out
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 20000


def test_run_case_returns_a_dataframe_with_units(tmp_path, fmu):
    frame = run_case(descent_case(tmp_path, ground_ft=4900), fmu, units="report",
                     columns=["h", "capsule.v_d"], interval=1.0)
    assert list(frame.columns) == ["time", "h", "capsule.v_d"]
    assert frame.attrs["units"] == {"time": "s", "h": "ft", "capsule.v_d": "ft/s"}
    assert frame.attrs["end"] == "ground"
    expected = 100.0 / V_TERMINAL                     # 2.92459 s from 5000 ft to 4900 ft
    np.testing.assert_allclose(frame["time"], [0.0, 1.0, 2.0, expected], atol=1e-7)
    np.testing.assert_allclose(frame["h"], H0 - V_TERMINAL * frame["time"], rtol=1e-9)
    touchdown = frame.attrs["touchdown"]
    assert touchdown["time"] == pytest.approx(expected, abs=1e-7)
    assert touchdown["bodies"][0]["descent_rate"] == pytest.approx(V_TERMINAL, rel=1e-9)


def unstable_case(tmp_path):
    """A canopy too light for its drag: 1 kg, inflating from t = 1 s to the default
    981 m2, its drag rate rho S C_A V / m about 9e3 1/s at the 10 m/s of a second's
    fall, beyond RK4's 2.8 at the 2 ms steps its riser needs (the riser's damping, c / m
    = 1000 1/s, sets those: a stiff riser no longer makes an unstable case): the FMU
    refuses the second step, far above ground."""
    path = tmp_path / "unstable.toml"
    path.write_text('[meta]\nid = "unstable"\n[chute]\nmass = "1 kg"\nfill_start = "1 s"\n'
                    '[solver]\nmax_step = "1 s"\n[run]\nstop_time = "20 s"\nstep = "1 s"\n')
    return path


def test_an_early_stop_says_the_fmus_reason_and_keeps_the_results(capsys, tmp_path, fmu):
    target = tmp_path / "u.csv"
    code, out, err = run(capsys, "run", unstable_case(tmp_path), "--fmu", fmu, "--csv", target)
    assert code == 1 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert err.startswith("parafmu run: error: unstable: the FMU stopped at t = 1 s before "
                          "the stop time 20 s: fmi2DoStep from t = 1 s over 1 s:")
    assert "not a touchdown" in err and "--verbose shows the FMU's log" in err
    header, data = read_csv(target)
    np.testing.assert_allclose(data[:, 0], [0.0, 1.0])
    assert data[0, 1] == pytest.approx(5000 * FT, rel=1e-15)
    with pytest.raises(IncompleteRun) as info:
        run_case(unstable_case(tmp_path), fmu)
    assert list(info.value.frame["time"]) == [0.0, 1.0]
    assert "fmi2DoStep from t = 1 s over 1 s" in info.value.fmu_message


def test_verbose_shows_the_fmu_log(capsys, tmp_path, fmu):
    code, out, err = run(capsys, "run", unstable_case(tmp_path), "--fmu", fmu, "--csv",
                         tmp_path / "v.csv", "--verbose")
    assert code == 1
    assert "FMU discard: fmi2DoStep from t = 1 s over 1 s" in err


def test_report_units_are_the_fmus_display_units(fmu):
    from fmpy import read_model_description

    from parafmu.app.results import REPORT_UNITS
    description = read_model_description(str(fmu))
    displays = {u.name: u.displayUnits[0] for u in description.unitDefinitions if u.displayUnits}
    output_units = {v.unit for v in description.modelVariables if v.causality == "output"}
    for unit in output_units - {"1", "s"}:
        name, size = REPORT_UNITS[unit]
        assert displays[unit].name == name
        assert displays[unit].factor * size == pytest.approx(1.0, rel=1e-14)


def test_degrees_beside_metres_and_a_plot_window(capsys, tmp_path, monkeypatch):
    """--angles deg: the angles (and their rates) in degrees, the lengths still in m;
    --window T0:T1: the plot draws that time only (issue 24, section 6)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    drawn = {}
    save = Figure.savefig

    def capture(fig, *args, **kwargs):
        drawn["xlim"] = fig.axes[0].get_xlim()
        drawn["x"] = np.concatenate([line.get_xdata() for line in fig.axes[0].lines])
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", capture)
    path = descent_case(tmp_path, stop="20 s")
    si, deg = tmp_path / "si.csv", tmp_path / "deg.csv"
    assert run(capsys, "run", path, "--csv", si)[0] == 0
    code, out, _ = run(capsys, "run", path, "--csv", deg, "--angles", "deg", "--plot",
                       tmp_path / "p.png", "--window", "2:5")
    assert code == 0
    (names_si, values_si), (names_deg, values_deg) = read_csv(si), read_csv(deg)
    assert "h [m]" in names_deg and "chute[1].flyout [deg]" in names_deg
    assert "chute[1].flyout [rad]" in names_si
    k_si, k_deg = names_si.index("chute[1].flyout [rad]"), names_deg.index("chute[1].flyout [deg]")
    np.testing.assert_allclose(values_deg[:, k_deg], np.degrees(values_si[:, k_si]),
                               rtol=1e-12, atol=1e-300)
    h = names_si.index("h [m]")
    np.testing.assert_array_equal(values_deg[:, names_deg.index("h [m]")], values_si[:, h])
    assert drawn["xlim"] == (2.0, 5.0) and drawn["x"].min() >= 2.0 and drawn["x"].max() <= 5.0
    for bad in ("5:2", "0:21", "a:3", "3"):
        code, _, err = run(capsys, "run", path, "--plot", tmp_path / "q.png", "--window", bad)
        assert code == 2 and "--window" in err and "0 <= T0 < T1 <= 20" in err
