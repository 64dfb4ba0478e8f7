"""The project's own C co-simulation host (``fmu_src/c/fmi2_host.c``) and its wrapper.

The FMUs are loaded the way a C host loads them: ``dlopen`` of the FMU's library, in an
environment without ``LD_PRELOAD``, ``PYTHONPATH``, ``PYTHONMALLOC`` or ``PYTHONHOME``
(:func:`parafmu.fmu_src.chost.clean_env`): the FMU's binary loads the libpython it was
built with, sets its home and adds its site folders by itself.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

from parafmu.fmu_src import chost
from parafmu.fmu_src.chost import build_host, clean_env, run_host

pytestmark = [pytest.mark.fmu,   # FMUs built and run in the C host
              pytest.mark.skipif(not sys.platform.startswith("linux"),
                                 reason="fmi2_host loads binaries/linux64")]

WIND_START = {"base_n": 2.0, "step_n": 3.0, "step_time": 0.5}
GROUND = {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True}


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    """The host, compiled into a fresh cache folder."""
    return build_host(tmp_path_factory.mktemp("chost-cache"))


@pytest.fixture(scope="module")
def capsule_fmu(fmu) -> Path:
    """``CapsuleParachutes.fmu`` with two parachutes (the session's, conftest.py)."""
    return fmu


@pytest.fixture(scope="module")
def env() -> dict:
    """A C host's environment: none of the variables that steer a Python."""
    env = clean_env()
    assert not {"LD_PRELOAD", "PYTHONPATH", "PYTHONMALLOC", "PYTHONHOME"} & set(env)
    return env


def fmpy_loop(fmu: Path, stop: float, step: float) -> tuple[list[str], np.ndarray]:
    """The capsule's Real outputs from an fmpy ``FMU2Slave`` stepped on the host's grid:
    ``doStep(k*h, h)``, one row at 0 and after every step (time column first)."""
    md = fmpy.read_model_description(str(fmu))
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    refs = [v.valueReference for v in outputs]
    unzipped = fmpy.extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmpy")
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0, stopTime=stop)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        rows = [[0.0, *slave.getReal(refs)]]
        for k in range(round(stop / step)):
            slave.doStep(k * step, step)
            rows.append([(k + 1) * step, *slave.getReal(refs)])
        slave.terminate()
        slave.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    return [v.name for v in outputs], np.array(rows)


def as_matrix(result: np.ndarray) -> np.ndarray:
    return np.column_stack([result[name] for name in result.dtype.names])


def test_clean_env_strips_the_python_variables():
    dirty = {"PATH": "/bin", "LD_PRELOAD": "/x.so", "PYTHONPATH": "/y",
             "PYTHONMALLOC": "malloc", "PYTHONHOME": "/z"}
    assert clean_env(dirty) == {"PATH": "/bin"}
    assert clean_env(dirty, PYTHONMALLOC="debug") == {"PATH": "/bin", "PYTHONMALLOC": "debug"}
    assert set(chost.PYTHON_VARIABLES) == {"LD_PRELOAD", "PYTHONPATH", "PYTHONMALLOC",
                                           "PYTHONHOME"}


def test_host_compiles_once_and_warning_free(host, tmp_path):
    assert host.is_file() and os.access(host, os.X_OK)
    mtime = host.stat().st_mtime_ns
    assert build_host(host.parent) == host and host.stat().st_mtime_ns == mtime
    # no diagnostics even when pedantic; the function-pointer typedefs match fmi2.h
    cc = shutil.which("cc") or shutil.which("gcc")
    done = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                           "-fsyntax-only", str(chost.SOURCE)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0 and not done.stderr, done.stderr
    # the host references no FMI symbol itself: everything comes from dlsym
    nm = shutil.which("nm")
    if nm:
        undefined = subprocess.run([nm, "-u", str(host)], capture_output=True, text=True,
                                   check=True).stdout
        assert "fmi2" not in undefined


def test_build_failure_names_the_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")
    with pytest.raises(RuntimeError, match="false"):
        build_host(tmp_path)
    monkeypatch.setenv("CC", "no-such-compiler-parafmu")
    with pytest.raises(RuntimeError, match="no-such-compiler-parafmu"):
        build_host(tmp_path)
    assert not list(tmp_path.iterdir())  # no partial executable left behind


def test_the_fmu_binary_is_built_with_cc(tmp_path, monkeypatch):
    """The FMU's build finds its compiler as the C host's does: $CC split as a shell
    would (a compiler with flags), else cc or gcc; a missing one is named."""
    from parafmu.fmu_src.packaging import BuildError, compile_binary
    target = tmp_path / "X.so"
    monkeypatch.setenv("CC", "no-such-compiler-parafmu -O1")
    with pytest.raises(BuildError, match="CC='no-such-compiler-parafmu -O1' was not found"):
        compile_binary(target, "X")
    cc = shutil.which("cc") or shutil.which("gcc")
    monkeypatch.setenv("CC", f"{cc} -DPARAFMU_A_FLAG_OF_CC")
    compile_binary(target, "X")
    assert target.stat().st_size > 0
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))   # no compiler on PATH
    with pytest.raises(BuildError, match=r"no C compiler found \(tried \$CC, cc and gcc"):
        compile_binary(tmp_path / "Y.so", "Y")
    assert not (tmp_path / "Y.so").exists()


def test_wind_step_in_c_host(host, wind_fmu, env, tmp_path):
    csv = tmp_path / "wind.csv"
    run = run_host(wind_fmu, stop=1.0, step=0.1, start_values=WIND_START, env=env,
                   csv=csv, host=host, timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.steps == 10 and run.realtime_factor > 0 and run.wall_s >= 0
    assert csv.read_text().splitlines()[0].startswith("time,")
    r = run.result
    assert r.dtype.names == ("time", "wind.n", "wind.e", "wind.d")
    np.testing.assert_allclose(r["time"], np.arange(11) * 0.1, rtol=0, atol=1e-15)
    before = r["time"] < 0.5 - 1e-9
    assert before.sum() == 5
    assert np.all(r["wind.n"][before] == 2.0) and np.all(r["wind.n"][~before] == 5.0)
    assert np.all(r["wind.e"] == 0.0) and np.all(r["wind.d"] == 0.0)


def test_wind_repeat_and_dlclose(host, wind_fmu, env):
    run = run_host(wind_fmu, stop=1.0, step=0.1, start_values=WIND_START, env=env,
                   repeat=20, outputs=["wind.n"], host=host, extra_args=["--dlclose"],
                   timeout=60)
    assert run.returncode == 0, run.stderr
    assert run.steps == 20 * 10
    assert run.result.dtype.names == ("time", "wind.n") and len(run.result) == 11
    assert run.result["wind.n"][-1] == 5.0


def test_error_at_initialisation_is_exit_2(host, wind_fmu, env):
    run = run_host(wind_fmu, stop=1.0, step=0.1, start_values={"step_time": float("nan")},
                   env=env, log=True, host=host, timeout=60)
    assert run.returncode == chost.EXIT_ERROR, run.stderr
    assert "fmi2ExitInitializationMode returned fmi2" in run.stderr
    assert "step_time" in run.stderr  # the FMU's own message, through the logger
    assert run.steps == 0 and len(run.result) == 0


def test_unknown_names_are_refused(host, wind_fmu):
    with pytest.raises(ValueError, match="no_such"):
        run_host(wind_fmu, stop=1.0, step=0.1, start_values={"no_such": 1.0}, host=host)
    with pytest.raises(ValueError, match="no_such"):
        run_host(wind_fmu, stop=1.0, step=0.1, outputs=["no_such"], host=host)


def test_missing_binary_is_exit_3(host, wind_fmu, tmp_path):
    import fmpy

    unzipped = Path(fmpy.extract(str(wind_fmu), unzipdir=str(tmp_path / "fmu")))
    shutil.rmtree(unzipped / "binaries")
    run = run_host(unzipped, stop=1.0, step=0.1, host=host, timeout=60)
    assert run.returncode == chost.EXIT_LOAD
    assert "cannot load" in run.stderr and "WindGust.so" in run.stderr
    assert run.result is None
    # a bare folder, straight on the command line
    empty = tmp_path / "empty"
    empty.mkdir()
    done = subprocess.run([str(host), str(empty), "--model-identifier", "Nothing", "--guid",
                           "{0}", "--stop", "1", "--step", "0.1"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == chost.EXIT_LOAD and "Nothing.so" in done.stderr


def test_bad_command_line_is_exit_4(host, tmp_path):
    for args in ([], [str(tmp_path), "--model-identifier", "X", "--guid", "g", "--stop",
                      "1", "--step", "0"],
                 [str(tmp_path), "--model-identifier", "X", "--guid", "g", "--stop", "1",
                  "--step", "0.1", "--set", "x=1:q:2"]):
        done = subprocess.run([str(host), *args], capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == chost.EXIT_USAGE and "usage:" in done.stderr


# ---- the capsule FMU in the C host: no preload, no PYTHONPATH, no PYTHONMALLOC ------

@pytest.fixture(scope="module")
def capsule_reference(capsule_fmu):
    """10 s at 0.01 s through fmpy (also compiles the kernels into the cache once)."""
    return fmpy_loop(capsule_fmu, stop=10.0, step=0.01)


def test_capsule_in_c_host_equals_fmpy(host, capsule_fmu, capsule_reference, env):
    """The C host starts the build's Python itself and gives fmpy's numbers exactly:
    the same binary, the same compiled step, the same grid (``%.17g`` in the CSV
    round-trips every double)."""
    names, reference = capsule_reference
    run = run_host(capsule_fmu, stop=10.0, step=0.01, env=env, host=host, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.steps == 1000
    assert run.result.dtype.names == ("time", *names)
    result = as_matrix(run.result)
    assert result.shape == reference.shape == (1001, 1 + len(names))
    assert np.array_equal(result, reference), np.max(np.abs(result - reference))
    assert np.ptp(run.result["h"]) > 50.0  # a real descent, not constants


def test_capsule_refused_parameter_is_exit_2_and_logged_without_log(host, capsule_fmu,
                                                                    env):
    run = run_host(capsule_fmu, stop=1.0, step=0.01, start_values={"capsule.mass": -1.0},
                   env=env, host=host, timeout=300)  # no --log: errors are logged anyway
    assert run.returncode == chost.EXIT_ERROR, run.stderr
    logged = [line for line in run.stderr.splitlines()
              if line.startswith("[CapsuleParachutes] fmi2Error")]
    assert any("capsule.mass" in line and "> 0 [kg]" in line for line in logged), \
        run.stderr
    assert "fmi2_host: fmi2ExitInitializationMode returned fmi2Error" in run.stderr
    assert run.steps == 0 and len(run.result) == 0


def test_capsule_ground_contact_is_exit_1(host, capsule_fmu, env):
    """fmi2Discard at ground contact; the host still terminates and frees the instance.
    A discard is no error: its reason is logged only with logging on (``--log``)."""
    run = run_host(capsule_fmu, stop=10.0, step=0.5, start_values=GROUND, env=env,
                   log=True, host=host, timeout=300)
    assert run.returncode == chost.EXIT_DISCARD, run.stderr
    assert "reach the ground" in run.stderr
    assert "fmi2_host: fmi2DoStep returned fmi2Discard" in run.stderr
    assert "logCalls: fmi2Terminate" in run.stderr and "logCalls: fmi2FreeInstance" in \
        run.stderr
    assert run.steps == 0 and len(run.result) == 1 and run.result["h"][0] == 5.0


def test_capsule_missing_build_python_is_exit_3_and_named(host, capsule_fmu, env, tmp_path):
    """Without the libpython recorded at build time, fmi2Instantiate fails and says which
    library it needs (an error: logged with logging off)."""
    unzipped = Path(fmpy.extract(str(capsule_fmu), unzipdir=str(tmp_path / "fmu")))
    record = unzipped / "resources" / "parafmu_fmu" / "python.txt"
    lines = record.read_text().splitlines()
    assert Path(lines[0]).is_file() and Path(lines[1]).is_dir()  # libpython, home
    missing = str(tmp_path / "gone" / Path(lines[0]).name)
    record.write_text("\n".join([missing, *lines[1:]]) + "\n")
    run = run_host(unzipped, stop=1.0, step=0.1, env=env, host=host, timeout=60)
    assert run.returncode == chost.EXIT_LOAD, run.stderr
    assert "fmi2Instantiate returned NULL" in run.stderr
    assert "needs the Python library it was built with" in run.stderr and missing in \
        run.stderr


@pytest.mark.parametrize("extra", [[], ["--dlclose"]], ids=["loaded", "dlclose"])
def test_capsule_repeat_in_one_process(host, capsule_fmu, capsule_reference, env, extra):
    """20 instantiate ... free cycles in one C process (the interpreter is started once
    and never finalized); every cycle starts afresh: the last gives fmpy's first second."""
    run = run_host(capsule_fmu, stop=1.0, step=0.01, env=env, repeat=20, host=host,
                   extra_args=extra, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.steps == 20 * 100
    assert np.array_equal(as_matrix(run.result), capsule_reference[1][:101])


# ---- the host's own status handling, against a scripted FMU written in C -------------

MOCK_FMU = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2.h"

/* VR 0 Real fail_at [s], VR 1 Integer outcome (fmi2Status returned by the doStep that
 * reaches fail_at), VR 2 Real output: the time, VR 3 Boolean flag (output VR 4 = flag),
 * (mock library for the host's tests; every call is echoed as "CALL <name>") */
typedef struct { const fmi2CallbackFunctions *cb; double t, fail_at; int outcome, flag;
                 char name[64]; } Mock;

#define CALL(c, what) do { (void)(c); fprintf(stderr, "CALL %s\n", what); } while (0)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Mock *m;
    (void)visible;
    CALL(0, "fmi2Instantiate");
    fprintf(stderr, "ARGS type=%d guid=%s resources=%s logging=%d\n", (int)type, guid,
            resources, (int)loggingOn);
    if (strcmp(guid, "{mock}") != 0) return NULL;
    m = cb->allocateMemory(1, sizeof *m);
    m->cb = cb; m->fail_at = 1e300; m->outcome = 0;
    strncpy(m->name, name, sizeof m->name - 1);
    cb->logger(cb->componentEnvironment, m->name, fmi2OK, "mock", "hello %s #%d", "log", 7);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { Mock *m = c; CALL(c, "fmi2FreeInstance");
    m->cb->freeMemory(m); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol,
                               fmi2Real start, fmi2Boolean sd, fmi2Real stop) {
    (void)td; (void)tol; (void)sd; (void)stop;
    CALL(c, "fmi2SetupExperiment"); ((Mock *)c)->t = start; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CALL(c, "fmi2EnterInitializationMode"); return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CALL(c, "fmi2ExitInitializationMode"); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { CALL(c, "fmi2Terminate"); return fmi2OK; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real v[]) {
    Mock *m = c; size_t i;
    for (i = 0; i < n; ++i) {
        if (vr[i] == 2) v[i] = m->t;
        else if (vr[i] == 4) v[i] = m->flag;
        else if (vr[i] == 0) v[i] = m->fail_at;
        else return fmi2Error;
    }
    fprintf(stderr, "GETREAL n=%zu\n", n);
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    CALL(c, "fmi2SetReal");
    if (n != 1 || vr[0] != 0) return fmi2Error;
    ((Mock *)c)->fail_at = v[0]; return fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    CALL(c, "fmi2SetInteger");
    if (n != 1 || vr[0] != 1) return fmi2Error;
    ((Mock *)c)->outcome = v[0]; return fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    CALL(c, "fmi2SetBoolean");
    if (n != 1 || vr[0] != 3) return fmi2Error;
    ((Mock *)c)->flag = v[0]; return fmi2OK; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Mock *m = c;
    (void)noSet;
    if (t < m->t - 1e-12 || t > m->t + 1e-12) {
        fprintf(stderr, "BAD TIME %.17g != %.17g\n", t, m->t); return fmi2Error; }
    if (t + h >= m->fail_at - 1e-12 && m->outcome != 0) {
        fprintf(stderr, "CALL fmi2DoStep failing\n");
        if (m->outcome == fmi2Warning) { m->t = t + h; }
        return (fmi2Status)m->outcome;
    }
    m->t = t + h;
    return fmi2OK;
}
"""


@pytest.fixture(scope="module")
def mock_fmu(tmp_path_factory) -> Path:
    """An unzipped FMU folder whose library ``Mock.so`` returns statuses on request."""
    root = tmp_path_factory.mktemp("mock fmu")  # a blank in the path: the URI encodes it
    (root / "resources").mkdir()
    binaries = root / "binaries" / "linux64"
    binaries.mkdir(parents=True)
    source = root / "mock.c"
    source.write_text(MOCK_FMU)
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                    f"-I{chost.SOURCE.parent}", "-o", str(binaries / "Mock.so"),
                    str(source)], check=True, capture_output=True, text=True, timeout=120)
    return root


def run_mock(host, mock_fmu, *args, guid="{mock}"):
    done = subprocess.run([str(host), str(mock_fmu), "--model-identifier", "Mock", "--guid",
                           guid, "--stop", "1", "--step", "0.1", "--output", "2", "4",
                           *args], capture_output=True, text=True, timeout=60)
    calls = [line.split()[1] for line in done.stderr.splitlines()
             if line.startswith("CALL ")]
    return done, calls


SEQUENCE = ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
            "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2ExitInitializationMode"]


def test_mock_sequence_csv_and_callbacks(host, mock_fmu, tmp_path):
    csv = tmp_path / "out.csv"
    done, calls = run_mock(host, mock_fmu, "--set", "fail_at=0:r:0.5", "outcome=1:i:0",
                           "flag=3:b:true", "--csv", str(csv), "--log")
    assert done.returncode == 0, done.stderr
    assert calls == SEQUENCE + ["fmi2Terminate", "fmi2FreeInstance"]
    assert "BAD TIME" not in done.stderr  # each step starts where the last one ended
    assert done.stderr.count("GETREAL n=2") == 11  # one fmi2GetReal per point
    assert "[Mock] fmi2OK mock: hello log #7" in done.stderr  # vsnprintf'd message
    resources = (mock_fmu / "resources").as_uri()
    assert f"type=1 guid={{mock}} resources={resources} logging=1" in done.stderr
    assert done.stdout.startswith("steps=10 wall_s=")
    lines = csv.read_text().splitlines()
    assert lines[0] == "time,2,4" and len(lines) == 12
    values = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(values[:, 1], values[:, 0], rtol=0, atol=1e-15)  # FMU's t
    assert np.array_equal(values[:, 0], np.arange(11) * 0.1)  # t0 + k*h, no summed drift
    assert np.all(values[:, 2] == 1.0)


@pytest.mark.parametrize("outcome, code, tail", [
    (1, 0, ["fmi2Terminate", "fmi2FreeInstance"]),            # fmi2Warning is OK
    (2, 1, ["fmi2Terminate", "fmi2FreeInstance"]),            # fmi2Discard
    (3, 2, ["fmi2FreeInstance"]),                             # fmi2Error: only free
    (4, 2, []),                                               # fmi2Fatal: nothing more
])
def test_mock_status_handling(host, mock_fmu, outcome, code, tail):
    done, calls = run_mock(host, mock_fmu, "--set", "fail_at=0:r:0.5",
                           f"outcome=1:i:{outcome}", "flag=3:b:0")
    assert done.returncode == code, done.stderr
    # the mock echoes every doStep from 0.4 s on: all six for a warning, else the first
    assert calls == SEQUENCE + ["fmi2DoStep"] * (6 if outcome == 1 else 1) + tail
    if code:
        assert "fmi2DoStep returned" in done.stderr and "at t=0.40000000000000002" in \
            done.stderr
    steps = 10 if code == 0 else 4
    assert done.stdout.startswith(f"steps={steps} ")


def test_mock_repeat_and_null_instance(host, mock_fmu, tmp_path):
    done, calls = run_mock(host, mock_fmu, "--repeat", "3", "--dlclose", "--quiet")
    assert done.returncode == 0 and done.stdout == ""
    assert calls == ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
                     "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2FreeInstance"] * 3
    done, calls = run_mock(host, mock_fmu, guid="{other}")
    assert done.returncode == chost.EXIT_LOAD and "fmi2Instantiate returned NULL" in done.stderr
    assert calls == ["fmi2Instantiate"]
