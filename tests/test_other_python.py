"""The FMU built here runs in another installed Python, and says what it lacks; it
records the Python that built it.

The FMU's binary uses the interpreter of the Python process that loads it (only
functions of Python's stable ABI), so an FMU built by this venv's Python runs in a host
of another minor version. The other Python is looked for on this machine, wherever it
is (``python3.N`` on ``PATH`` and in the usual install folders, pyenv's versions
wherever ``pyenv root`` says); the test gets its own venv with fmpy (and later scipy)
from PyPI. In a host without Python of its own the binary loads the build's libpython,
which the FMU records: it must be the library this very process runs on.
"""

import glob
import json
import re
import sysconfig
import zipfile
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

#: minor versions the FMU supports (the binary needs Python >= 3.10)
SUPPORTED = range(10, 16)
#: what a host process inherits from the test run but must not see
PYTHON_VARIABLES = ("LD_PRELOAD", "PYTHONPATH", "PYTHONMALLOC", "PYTHONHOME")

HOST = textwrap.dedent("""
    import json, sys, fmpy
    messages = []
    try:
        r = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.1,
                              start_values={"init.v_d": 10.4219, "riser.model": 0},
                              debug_logging=True,
                              logger=lambda *a: messages.append(a[-1].decode()))
        print(json.dumps({"h": list(map(float, r["h"])), "version": sys.version}))
    except Exception as exc:
        print(json.dumps({"error": str(exc), "messages": messages, "version": sys.version}))
""")

_PROBE = "import sys, venv; print(sys.version_info[0], sys.version_info[1], sys.executable)"


def _pyenv_pythons() -> list[str]:
    roots = [os.environ.get("PYENV_ROOT"), str(Path.home() / ".pyenv")]
    executable = shutil.which("pyenv")
    if executable:   # <root>/bin/pyenv (a HOME elsewhere does not move the installation)
        roots.append(str(Path(executable).resolve().parents[1]))
    if executable:
        try:
            asked = subprocess.run(["pyenv", "root"], capture_output=True, text=True,
                                   timeout=60, env=_host_env())
            roots.append(asked.stdout.strip())
        except (OSError, subprocess.TimeoutExpired):
            pass
    found = []
    for root in filter(None, roots):
        found += sorted(glob.glob(os.path.join(root, "versions", "3.*", "bin", "python3")))
    return found


def _installed_pythons() -> list[str]:
    """``python3.N`` in the folders Pythons are installed to, besides ``PATH``."""
    folders = ["/usr/bin", "/usr/local/bin", *glob.glob("/opt/*/bin"),
               *glob.glob("/opt/python*/*/bin")]
    return [path for folder in folders for minor in SUPPORTED
            if os.access(path := os.path.join(folder, f"python3.{minor}"), os.X_OK)]


def other_python_candidates() -> list[tuple[tuple[int, int], str]]:
    """Other Pythons >= 3.10 with ``venv``: ((major, minor), executable), the nearest
    minor version to this one first (newer before older), none of this minor version."""
    here = sys.version_info[:2]
    paths = [shutil.which(f"python3.{minor}") for minor in SUPPORTED]
    paths += _installed_pythons() + _pyenv_pythons()
    found = {}
    for path in filter(None, paths):
        try:
            probe = subprocess.run([path, "-c", _PROBE], capture_output=True, text=True,
                                   timeout=60, env=_host_env())
        except (OSError, subprocess.TimeoutExpired):
            continue
        if probe.returncode != 0 or not probe.stdout.strip():
            continue  # e.g. a pyenv shim of an uninstalled version, or no venv module
        major, minor, executable = probe.stdout.split(maxsplit=2)
        version = (int(major), int(minor))
        if version != here and version[0] == 3 and version[1] in SUPPORTED:
            found.setdefault(version, executable.strip())
    return sorted(found.items(), key=lambda item: (abs(item[0][1] - here[1]), -item[0][1]))


def _host_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in PYTHON_VARIABLES}


@pytest.fixture(scope="module")
def other_venv(tmp_path_factory):
    candidates = other_python_candidates()
    if not candidates:
        pytest.fail(f"no other Python >= 3.10 than {sys.version.split()[0]} with the venv "
                    "module found (looked for python3.10 ... python3.15 on PATH, in /usr/bin, "
                    "/usr/local/bin and /opt, and in pyenv's versions): install one to run "
                    "this test, e.g. "
                    "`pyenv install 3.12` or Debian's python3.N and python3.N-venv")
    _, python = candidates[0]
    venv = tmp_path_factory.mktemp("otherpy") / "venv"
    subprocess.run([python, "-m", "venv", str(venv)], check=True, timeout=300,
                   env=_host_env())
    pip_install(venv / "bin" / "python", "fmpy")
    return venv / "bin" / "python"


def pip_install(python, *packages):
    run = subprocess.run([str(python), "-m", "pip", "install", "-q", *packages],
                         capture_output=True, text=True, timeout=900, env=_host_env())
    assert run.returncode == 0, f"pip install {' '.join(packages)} in {python}:\n{run.stderr}"


def host(python, fmu, tmp_path):
    """Run HOST in `python` with none of the Python variables this test run may have
    (the README's PYTHONMALLOC=malloc included: the FMU needs no allocator setting)."""
    script = tmp_path / "host.py"
    script.write_text(HOST)
    run = subprocess.run([str(python), str(script), str(fmu)], capture_output=True, text=True,
                         timeout=900, env=_host_env())
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_fmu_runs_in_another_python_and_names_what_is_missing(fmu, other_venv, tmp_path):
    built_by = sys.version_info[:2]
    # fmpy brings numpy, but not scipy: the FMU says so instead of failing obscurely
    missing = host(other_venv, fmu, tmp_path)
    assert "error" in missing, missing
    other = tuple(int(x) for x in missing["version"].split()[0].split(".")[:2])
    assert other != built_by and other >= (3, 10), missing["version"]
    assert any("needs scipy" in m and "has no scipy" in m for m in missing["messages"]), missing
    # with scipy (and no numba: the kernels run as plain Python) it gives our results
    pip_install(other_venv, "scipy")
    there = host(other_venv, fmu, tmp_path)
    here = host(sys.executable, fmu, tmp_path)
    assert "h" in there, there
    assert there["version"] == missing["version"]  # the host's own interpreter ran it
    assert there["h"] == pytest.approx(here["h"], rel=1e-12)
    assert there["h"][-1] == pytest.approx(1524.0 - 10.4219, rel=1e-6)


def _mapped_libpythons() -> set[Path]:
    """The libpython files this process has mapped (Linux: /proc/self/maps),
    independently of how the build looks for it: none for an interpreter with libpython
    linked in statically (Debian's /usr/bin/python3)."""
    maps = Path("/proc/self/maps").read_text()
    return {Path(line.split(None, 5)[5].strip()) for line in maps.splitlines()
            if len(line.split(None, 5)) == 6
            and re.search(r"/libpython3[^/]*\.so", line.split(None, 5)[5])}


def _library_version(path: Path) -> str:
    """Py_GetVersion() of a libpython, loaded in a process of its own."""
    code = ("import ctypes, sys; lib = ctypes.CDLL(sys.argv[1]); "
            "lib.Py_GetVersion.restype = ctypes.c_char_p; print(lib.Py_GetVersion().decode())")
    run = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    return run.stdout.strip()


def test_fmu_records_the_builds_libpython(fmu):
    """python.txt: the shared library this process runs on (as sysconfig names it), the
    Python's home, and the site folder of the numpy this process imports."""
    import numpy

    with zipfile.ZipFile(fmu) as archive:
        lines = archive.read("resources/parafmu_fmu/python.txt").decode().splitlines()
    assert sysconfig.get_config_var("Py_ENABLE_SHARED"), "this Python has no libpython"
    recorded = Path(lines[0])
    assert recorded.is_absolute() and recorded.is_file(), lines[0]
    assert recorded.name in {sysconfig.get_config_var("INSTSONAME"),
                             sysconfig.get_config_var("LDLIBRARY")}
    mapped = _mapped_libpythons()
    if mapped:   # the interpreter runs on a shared libpython: that one
        assert len(mapped) == 1 and os.path.samefile(recorded, mapped.pop()), mapped
    # either way, the library is this Python's version (a C host will run on it)
    assert _library_version(recorded).split()[0] == sys.version.split()[0]
    assert lines[1] == sys.base_prefix
    assert str(Path(numpy.__file__).parents[1]) in lines[2:]
