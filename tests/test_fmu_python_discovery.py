"""How the FMU's binary finds Python in a C host: the build's libpython, home and site
folders recorded in ``resources/parafmu_fmu/python.txt``, and a clear refusal when
that Python is gone."""

import sys
import sysconfig
import zipfile
from pathlib import Path

from parafmu.fmu_src.chost import run_host
from parafmu.fmu_src.packaging import libpython


def recorded(fmu) -> list[str]:
    with zipfile.ZipFile(fmu) as archive:
        return archive.read("resources/parafmu_fmu/python.txt").decode().splitlines()


def test_the_build_python_is_recorded(fmu):
    lines = recorded(fmu)
    assert lines[0] == libpython() and Path(lines[0]).is_file()
    assert lines[1] == sys.base_prefix
    assert sysconfig.get_paths()["purelib"] in lines[2:]


def with_python_record(fmu, target: Path, first_line: str) -> Path:
    """A copy of the FMU whose recorded libpython is ``first_line``."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "resources/parafmu_fmu/python.txt":
                lines = data.decode().splitlines()
                data = "\n".join([first_line, *lines[1:]]).encode() + b"\n"
            zout.writestr(item, data)
    return target


def test_a_missing_build_python_fails_instantiation_with_its_name(fmu, tmp_path):
    gone = "/nonexistent/python/lib/libpython3.99.so.1.0"
    broken = with_python_record(fmu, tmp_path / "CapsuleParachutes.fmu", gone)
    run = run_host(broken, stop=0.1, step=0.01)
    assert run.returncode == 3, (run.returncode, run.stderr)
    assert "fmi2Instantiate" in run.stderr and gone in run.stderr
    assert "needs the Python library it was built with" in run.stderr


def test_the_c_host_runs_with_the_recorded_python(fmu):
    run = run_host(fmu, stop=1.0, step=0.01, outputs=["h"])
    assert run.returncode == 0, run.stderr
    assert run.result["time"][-1] == 1.0 and run.result["h"][-1] < run.result["h"][0]


def with_site_folders(fmu, target: Path, folders: list[str]) -> Path:
    """A copy of the FMU whose recorded site folders are ``folders``."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "resources/parafmu_fmu/python.txt":
                lines = data.decode().splitlines()
                data = "\n".join([*lines[:2], *folders]).encode() + b"\n"
            zout.writestr(item, data)
    return target


def test_a_moved_build_environment_is_said_at_instantiation(fmu, tmp_path):
    """The build's venv renamed (issue 25, section 4): the C host runs the FMU on the
    base Python's own packages, and says so as a Warning naming the missing folder,
    the Python and where each package came from (and what a missing numba costs)."""
    import subprocess
    gone = "/nonexistent/venv/lib/python3/site-packages"
    moved = with_site_folders(fmu, tmp_path / "CapsuleParachutes.fmu", [gone])
    base = subprocess.run(
        [str(Path(sys.base_prefix) / "bin" / "python3"), "-c",
         "import importlib.util as u; print(*[bool(u.find_spec(m)) for m in "
         "('numpy', 'scipy', 'numba')])"], capture_output=True, text=True, check=True)
    numpy, scipy, numba = (word == "True" for word in base.stdout.split())
    run = run_host(moved, stop=0.1, step=0.01, log=True, outputs=["h"])
    if not (numpy and scipy):      # nothing to run on: refused, the folder named
        assert run.returncode == 3 and gone in run.stderr and "is gone" in run.stderr
        return
    assert run.returncode == 0, run.stderr
    assert f"the site folder the FMU was built with, {gone}, is gone" in run.stderr
    assert f"running on Python {sys.version.split()[0]} at {sys.base_prefix}" in run.stderr
    assert ("numba not found" in run.stderr) == (not numba)
    assert run.result["h"][-1] < run.result["h"][0]
