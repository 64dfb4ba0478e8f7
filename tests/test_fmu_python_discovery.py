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
