"""The built FMU in independent co-simulation masters (libcosim, Ecos and the OSP system structure).

* fmpy, libcosim (libcosimpy) and Ecos (ecospy) run cases 1–7 with the same
  communication steps and agree to 1e-9 relative on the compared outputs;
* the system wind source FMU → capsule FMU, built in libcosim, in Ecos and loaded from an
  OSP system-structure file, matches the capsule alone driven through fmpy inputs;
* the Ecos command-line tool (a C++ host) runs the FMU with no preload and no Python
  variables in its environment (the FMU's binary loads the build's libpython itself);
* the wrappers report what failed instead of crashing or returning a wrong history.
"""

import dataclasses
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import case, fmutool_check
from parafmu.app.figures import history
from parafmu.app.masters import (MasterError, build_system, preflight, run_case_connected,
                                 run_case_ecos, run_case_libcosim)
from parafmu.app.ospsystem import NAMESPACE, run_osp_system, write_osp_system
from parafmu.app.runner import IncompleteRun, run_case_fmu
from parafmu.model.parameters import replace_windfield

pytestmark = [pytest.mark.masters, pytest.mark.fmu]

TOLERANCE = 1e-9
CASES = ["case01", "case02", "case03", "case04", "case05", "case06a", "case06b", "case06c",
         "case07"]
RUNNERS = {"libcosim": run_case_libcosim, "ecos": run_case_ecos}


def recorded(names):
    """Outputs to record so that every compared (possibly derived) name can be formed."""
    out = []
    for name in names:
        if name in ("swing_e", "swing_n"):
            axis = name[-1]
            need = [f"chute[1].r_{axis}", f"capsule.r_{axis}", "chute[1].r_d", "capsule.r_d"]
        elif name.endswith(".azimuth_unwrapped"):
            need = [name.replace("_unwrapped", "")]
        else:
            need = [name]
        out += [n for n in need if n not in out]
    return out


def relative_differences(result, reference, names) -> dict:
    """max_t |result − reference| / max_t |reference| per name."""
    out = {}
    for name in names:
        ref = history(reference, name)
        scale = np.max(np.abs(ref))
        assert scale > 0.0, f"{name}: reference history is identically zero"
        out[name] = float(np.max(np.abs(history(result, name) - ref)) / scale)
    return out


def assert_agree(result, reference, names, label):
    assert result.shape == reference.shape, f"{label}: {result.shape} vs {reference.shape}"
    assert np.max(np.abs(result["time"] - reference["time"])) <= 1e-12 * reference["time"][-1]
    diffs = relative_differences(result, reference, names)
    worst = max(diffs, key=diffs.get)
    print(f"{label}: largest relative difference {diffs[worst]:.2e} ({worst})")
    assert all(d <= TOLERANCE for d in diffs.values()), f"{label}: {diffs}"


# -- 1. three masters, cases 1–7 ------------------------------------------------------

@pytest.mark.parametrize("name", CASES)
def test_libcosim_and_ecos_agree_with_fmpy(fmu, name):
    c = case(name)
    compare = c.reference["compare"]
    output = recorded(compare)
    reference = run_case_fmu(c, fmu, output=output)
    assert len(reference) == round(c.stop_time / c.step) + 1
    for master, run in RUNNERS.items():
        result = run(c, fmu, output=output)
        assert list(result.dtype.names) == ["time"] + output
        assert_agree(result, reference, compare, f"{name} {master}")


def test_default_output_is_every_output_like_fmpy(fmu):
    c = dataclasses.replace(case("case03"), stop_time=0.1)
    reference = run_case_fmu(c, fmu)
    for run in RUNNERS.values():
        result = run(c, fmu)
        assert result.dtype.names == reference.dtype.names
        for name in reference.dtype.names:
            assert np.allclose(result[name], reference[name], rtol=1e-9, atol=1e-12), name


# -- 2. the connected system: wind FMU → capsule FMU ---------------------------------

def _with_wind(c, **changes):
    return dataclasses.replace(c, params=replace_windfield(c.params, **changes))


CONNECTED = {
    "case03": lambda: case("case03"),
    "case05": lambda: case("case05"),
    # steps in mid-run, on the communication grid: the timing of the step is exercised
    "case05-step-at-2.5s": lambda: _with_wind(case("case05"), shear_time=2.5),
    "case03-base-and-step-at-4s": lambda: _with_wind(case("case03"), n=-1.5, e=2.0,
                                                     shear_time=4.0),
}


@pytest.mark.parametrize("name", CONNECTED)
def test_connected_system_matches_fmpy_inputs(fmu, wind_fmu, tmp_path, name):
    c = CONNECTED[name]()
    compare = c.reference["compare"]
    output = recorded(compare)
    reference = run_case_fmu(c, fmu, wind_as_input=True, output=output)
    for master in ("libcosim", "ecos"):
        result = run_case_connected(c, fmu, wind_fmu, master, output=output)
        assert_agree(result, reference, compare, f"{name} connected in {master}")
    # the OSP file in another folder than the FMUs: sources are relative paths
    osp = write_osp_system(tmp_path / "system", fmu, wind_fmu, c)
    result = run_osp_system(osp, c, fmu, wind_fmu, output=output)
    assert_agree(result, reference, compare, f"{name} from {osp.name}")


def test_connected_result_resolves_the_wind_step_time(fmu, wind_fmu):
    """A step one communication step late gives a clearly different history: the
    agreement above is not insensitive to the wind's timing."""
    c = CONNECTED["case05-step-at-2.5s"]()
    output = recorded(c.reference["compare"])
    reference = run_case_fmu(c, fmu, wind_as_input=True, output=output)
    late = _with_wind(c, shear_time=2.5 + c.step)
    result = run_case_libcosim(late, fmu, output=output, wind_fmu=wind_fmu)
    assert max(relative_differences(result, reference, ["capsule.v_n"]).values()) > 1e-6


def test_osp_file_is_reusable_system_structure(fmu, wind_fmu, tmp_path):
    c = case("case05")
    copies = tmp_path / "fmus"
    copies.mkdir()
    capsule, wind = (Path(shutil.copy2(p, copies)) for p in (fmu, wind_fmu))
    path = write_osp_system(tmp_path / "run" / "OspSystemStructure.xml", capsule, wind, c)
    root = ET.parse(path).getroot()
    ns = {"osp": NAMESPACE}
    assert root.tag == f"{{{NAMESPACE}}}OspSystemStructure" and root.get("version") == "0.1"
    assert float(root.find("osp:BaseStepSize", ns).text) == c.step
    assert float(root.find("osp:EndTime", ns).text) == c.stop_time
    simulators = {s.get("name"): s for s in root.iterfind("osp:Simulators/osp:Simulator", ns)}
    assert set(simulators) == {"capsule", "wind"}
    for name, target in (("capsule", capsule), ("wind", wind)):
        source = simulators[name].get("source")
        assert not os.path.isabs(source)
        assert (path.parent / source).resolve() == target.resolve()
    system = build_system(c, capsule, wind)
    for model in system.models:
        values = simulators[model.name].findall("osp:InitialValues/osp:InitialValue", ns)
        assert {v.get("variable") for v in values} == set(model.values)
        for v in values:
            (typed,) = list(v)
            text = typed.get("value")
            value = {"Real": float, "Integer": int}.get(
                typed.tag.split("}")[1], lambda s: s == "true")(text)
            assert value == model.typed(v.get("variable")), v.get("variable")
    pairs = [[(v.get("simulator"), v.get("name")) for v in conn.iterfind("osp:Variable", ns)]
             for conn in root.iterfind("osp:Connections/osp:VariableConnection", ns)]
    assert pairs == [[("wind", f"wind.{a}"), ("capsule", f"wind.{a}")] for a in "ned"]
    # the case's wind is in the wind source, not in the capsule's parameters
    capsule_values = {v.get("variable"): float(list(v)[0].get("value"))
                      for v in simulators["capsule"].iterfind("osp:InitialValues/osp:InitialValue", ns)
                      if list(v)[0].tag.endswith("Real")}
    assert capsule_values["windfield.shear_n"] == 0.0
    wind_values = {v.get("variable"): float(list(v)[0].get("value"))
                   for v in simulators["wind"].iterfind("osp:InitialValues/osp:InitialValue", ns)}
    assert wind_values["step_n"] == c.params.windfield.shear_n != 0.0


def test_command_lines_build_the_wind_fmu_and_write_the_osp_file(fmu, tmp_path, capsys):
    from parafmu.app.ospsystem import main as osp_main
    from parafmu.fmu_src.build_wind import main as wind_main

    assert wind_main([str(tmp_path / "dist")]) == 0
    wind = tmp_path / "dist" / "WindGust.fmu"
    assert validate_fmu(str(wind)) == []
    c = case("case03")
    assert osp_main([str(c.path), str(tmp_path / "system"), "--capsule", str(fmu),
                     "--wind", str(wind)]) == 0
    path = tmp_path / "system" / "OspSystemStructure.xml"
    assert str(path) in capsys.readouterr().out
    root = ET.parse(path).getroot()
    sources = [s.get("source") for s in root.iter(f"{{{NAMESPACE}}}Simulator")]
    assert [(path.parent / s).resolve() for s in sources] == [Path(fmu).resolve(), wind.resolve()]


# -- the wind-source FMU ---------------------------------------------------------------

def test_wind_fmu_passes_fmpy_validation_and_fmutool_check(wind_fmu):
    assert validate_fmu(str(wind_fmu)) == []
    fmutool_check(wind_fmu)


def test_wind_fmu_variables_are_described(wind_fmu):
    description = fmpy.read_model_description(str(wind_fmu))
    assert description.coSimulation.modelIdentifier == "WindGust"
    variables = {v.name: v for v in description.modelVariables}
    outputs = {n for n, v in variables.items() if v.causality == "output"}
    assert outputs == {"wind.n", "wind.e", "wind.d"}
    assert {n for n, v in variables.items() if v.causality == "parameter"} == {
        "base_n", "base_e", "base_d", "step_n", "step_e", "step_d", "step_time"}
    assert all(v.description for v in variables.values())
    assert all(variables[n].unit == "m/s" for n in outputs)
    assert variables["step_time"].unit == "s"
    initial = {u.variable.name for u in description.initialUnknowns}
    assert initial == outputs


@pytest.mark.parametrize("step_time, first", [(0.3, 3), (0.25, 3), (0.0, 0), (-1.0, 0),
                                              (2.0, 20)])
def test_wind_step_acts_from_the_communication_point_at_or_after_step_time(
        wind_fmu, step_time, first):
    values = {"base_n": 1.0, "base_e": -2.0, "base_d": 0.5, "step_n": 3.0, "step_e": 0.0,
              "step_d": -4.0, "step_time": step_time}
    r = fmpy.simulate_fmu(str(wind_fmu), stop_time=2.0, output_interval=0.1,
                          start_values=values)
    assert len(r) == 21
    stepped = np.arange(len(r)) >= first
    assert np.array_equal(r["wind.n"], np.where(stepped, 4.0, 1.0))
    assert np.array_equal(r["wind.e"], np.full(len(r), -2.0))
    assert np.array_equal(r["wind.d"], np.where(stepped, -3.5, 0.5))


# -- failures are reported -------------------------------------------------------------

@pytest.mark.parametrize("master", RUNNERS)
def test_missing_broken_or_foreign_fmu_is_reported(fmu, tmp_path, master):
    c = case("case01")
    run = RUNNERS[master]
    with pytest.raises(MasterError, match="no such file"):
        run(c, tmp_path / "missing.fmu")
    broken = tmp_path / "broken.fmu"
    broken.write_text("not an FMU")
    with pytest.raises(MasterError, match="cannot be loaded"):
        run(c, broken)
    nobinary = tmp_path / "nobinary.fmu"   # Ecos would crash on it
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(nobinary, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item))
    with pytest.raises(MasterError, match="no binary for this platform"):
        run(c, nobinary)


@pytest.mark.parametrize("master", RUNNERS)
def test_run_that_stops_early_is_reported(fmu, master):
    """Ground impact at t = 4.7 s: fmpy, libcosim and Ecos report the same time (Ecos
    itself ignores the FMU's fmi2Discard; the wrapper sees the frozen state)."""
    c = case("case01")
    low = dataclasses.replace(c, params=c.params.with_values({"init.h": 50.0}), stop_time=10.0)
    with pytest.raises(IncompleteRun, match="t = 4.7 s"):
        run_case_fmu(low, fmu, output=["h"])
    with pytest.raises(IncompleteRun, match=f"{'Ecos' if master == 'ecos' else 'libcosim'} "
                                            r"stopped at t = 4\.7 s before the stop time 10 s"):
        RUNNERS[master](low, fmu, output=["h"])


def test_libcosim_setter_returning_false_is_reported(fmu, monkeypatch):
    from libcosimpy.CosimExecution import CosimExecution
    monkeypatch.setattr(CosimExecution, "real_initial_value", lambda self, *args: False)
    with pytest.raises(MasterError, match=r"libcosim refused the start value capsule\.capsule\.mass"):
        run_case_libcosim(case("case01"), fmu)


def test_ecos_start_value_not_taking_effect_is_reported(fmu, monkeypatch):
    """Ecos applies a parameter set without reporting names it does not use."""
    import ecospy
    original = ecospy.EcosSimulationStructure.add_parameter_set

    def drop_init_h(self, name, parameters):
        if isinstance(parameters, dict):   # (the original calls itself with a set object)
            parameters = {k: v for k, v in parameters.items() if k != "capsule::init.h"}
        return original(self, name, parameters)

    monkeypatch.setattr(ecospy.EcosSimulationStructure, "add_parameter_set", drop_init_h)
    with pytest.raises(MasterError, match=r"Ecos: start values of capsule did not take effect: init\.h"):
        run_case_ecos(case("case01"), fmu)


def test_failing_initialisation_is_refused_before_the_master(fmu, wind_fmu):
    """libcosim aborts the process when a pythonfmu model fails its initialisation
    (fmi2Fatal); the preflight refuses such a system with the parameter's name."""
    system = build_system(case("case05"), fmu, wind_fmu)
    preflight(system)
    system.models[1].values["base_n"] = math.nan
    with pytest.raises(MasterError, match="wind FMU would fail its initialisation: base_n = nan"):
        preflight(system)


def test_unknown_master_and_output_are_reported(fmu, wind_fmu):
    with pytest.raises(ValueError, match="master = 'cosim'"):
        run_case_connected(case("case03"), fmu, wind_fmu, "cosim")
    with pytest.raises(MasterError, match="no output"):
        run_case_libcosim(case("case03"), fmu, output=["h", "altitude"])


# -- 3. a non-Python host: the Ecos command-line tool ----------------------------------

def _ecos_cli(tmp_path) -> Path:
    """The ``ecos`` tool shipped in ecospy's ``binaries`` (the wheel installs it without
    the executable bit, so a copy is made executable)."""
    import ecospy
    source = Path(ecospy.__file__).parent / "binaries" / "ecos"
    assert source.is_file(), source
    tool = tmp_path / "ecos"
    shutil.copy2(source, tool)
    tool.chmod(0o755)
    return tool


def _cli_env(tmp_path, **extra):
    """The test's environment without ``LD_PRELOAD``, ``PYTHONPATH``, ``PYTHONMALLOC`` and
    ``PYTHONHOME``; the tool's FMU extraction folders go below tmp_path (a crashed tool
    leaves them behind)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONMALLOC", "PYTHONHOME")}
    (tmp_path / "tmp").mkdir(exist_ok=True)
    env.update(TMPDIR=str(tmp_path / "tmp"), **extra)
    return env


def test_ecos_cli_runs_the_fmu_without_preload_or_python_variables(fmu, tmp_path):
    """A C++ host that knows nothing of Python: the FMU's binary dlopens the libpython
    recorded at build time, sets that Python's home and adds its site folders (numpy,
    scipy, numba); nothing is preloaded and no Python variable is set."""
    tool = _ecos_cli(tmp_path)
    env = _cli_env(tmp_path)
    assert not {"LD_PRELOAD", "PYTHONPATH", "PYTHONMALLOC", "PYTHONHOME"} & set(env)
    step, stop = 0.1, 2.0
    run = subprocess.run(  # the tool stops one step short of --stopTime: ask for half more
        [str(tool), "simulate", "--path", str(fmu), "--stopTime", str(stop + step / 2),
         "--stepSize", str(step), "-l", "err"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    csv = tmp_path / "CapsuleParachutes.csv"
    header = [h.strip() for h in csv.read_text().splitlines()[0].split(",")]
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    columns = {h.removeprefix("instance::").removesuffix("[REAL]"): data[:, j]
               for j, h in enumerate(header)}
    reference = fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=step)
    assert len(data) == len(reference) == 21
    assert np.allclose(columns["time"], reference["time"], rtol=0, atol=1e-6)
    outputs = [n for n in reference.dtype.names if n != "time"]
    assert set(outputs) <= set(columns)
    moving = 0
    for name in outputs:
        # the tool writes 6 decimals (std::to_string): rounding error <= 5e-7
        assert np.max(np.abs(columns[name] - reference[name])) <= 5.0001e-7, name
        moving += np.ptp(reference[name]) > 1e-3
    assert moving >= 10   # a real motion, not a comparison of constants


def test_ecos_cli_is_told_which_python_library_is_missing(fmu, tmp_path):
    """An FMU whose recorded libpython is gone fails fmi2Instantiate with a message naming
    the library, which reaches the tool's log. (The tool itself ignores the failure and
    logs FMU errors at its debug level; a run shorter than about ten steps also ends in
    its own SIGFPE, whatever the FMU: hence 2 s here and no check of its exit status.)"""
    missing = "/nonexistent/parafmu-test/libpython3.so.1.0"
    broken = tmp_path / "broken" / fmu.name
    broken.parent.mkdir()
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(broken, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename.endswith("parafmu_fmu/python.txt"):
                lines = data.decode().splitlines()
                data = "\n".join([missing, *lines[1:]]).encode() + b"\n"
            zout.writestr(info, data)
    tool = _ecos_cli(tmp_path)
    run = subprocess.run(
        [str(tool), "simulate", "--path", str(broken), "--stopTime", "2.05", "--stepSize",
         "0.1", "-l", "debug"], cwd=tmp_path, env=_cli_env(tmp_path), capture_output=True,
        text=True, timeout=300)
    text = run.stdout + run.stderr
    assert "fmi2Instantiate" in text and "needs the Python library it was built with" in text
    assert missing in text, text[-3000:]
