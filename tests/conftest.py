"""Shared fixtures: the FMU is built once per test session from the working tree."""

import subprocess
import sys
from pathlib import Path

import pytest

from parafmu.fmu_src.build import build_fmu
from parafmu.model.cases import load_case

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


@pytest.fixture(scope="session")
def fmu_factory(tmp_path_factory):
    """Build (once each) and return the FMU for N parachutes."""
    built = {}

    def get(n: int = 2) -> Path:
        if n not in built:
            built[n] = build_fmu(tmp_path_factory.mktemp(f"fmu{n}"), chutes=n,
                                 progress=lambda _: None)
        return built[n]

    return get


@pytest.fixture(scope="session")
def fmu(fmu_factory) -> Path:
    """The two-parachute FMU."""
    return fmu_factory(2)


def case(name: str):
    """Load ``cases/<name>*.toml``."""
    (path,) = sorted(CASES.glob(f"{name}*.toml"))
    return load_case(path)



def fmutool_check(fmu) -> str:
    """Run ``fmutool -input FMU -check``; assert it passes, return what it printed."""
    tool = Path(sys.executable).with_name("fmutool")
    run = subprocess.run([str(tool), "-input", str(fmu), "-check"], capture_output=True,
                         text=True, timeout=300)
    text = run.stdout + run.stderr
    assert run.returncode == 0, text
    assert "compliant with FMI-2.0" in text and "No semantic error" in text
    return text
