"""The FMU's binary as a file: the glibc it needs, read from the ELF file and by objdump,
against the figure docs/fmu.md states and the build prints."""

import platform
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from parafmu.fmu_src import elf
from parafmu.fmu_src.packaging import compile_binary

ROOT = Path(__file__).resolve().parents[1]
GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"
X86_64 = platform.machine() in ("x86_64", "AMD64")



def require_glibc_and_objdump():
    """The FMU is built for Linux with glibc, and gcc brings binutils' objdump (the
    reference these tests read the binary against): without them the test fails,
    saying which, rather than passing untested."""
    assert GLIBC, "these tests check a binary built for a Linux glibc system"
    assert shutil.which("objdump"), "objdump (binutils, installed with gcc) is needed"


def version(name: str) -> tuple[int, ...]:
    """``GLIBC_2.2.5`` or ``2.2.5`` → (2, 2, 5)."""
    return tuple(int(part) for part in name.removeprefix("GLIBC_").split("."))


def documented_glibc() -> str:
    """The minimum glibc docs/fmu.md states for x86-64."""
    text = (ROOT / "docs" / "fmu.md").read_text()
    (figure,) = re.findall(r"needs glibc ≥ (\d+(?:\.\d+)+) on x86-64", text)
    return figure


def objdump_glibc(binary: Path) -> list[str]:
    """The GLIBC_ versions of the binary's dynamic symbols, as ``objdump -T`` lists them."""
    out = subprocess.run(["objdump", "-T", str(binary)], capture_output=True, text=True,
                         check=True).stdout
    return re.findall(r"\(?(GLIBC_\d+(?:\.\d+)+)\)?", out)


@pytest.fixture(scope="module")
def binary(fmu, tmp_path_factory) -> Path:
    """The built FMU's binary, unpacked."""
    folder = tmp_path_factory.mktemp("binary")
    with zipfile.ZipFile(fmu) as z:
        (name,) = [n for n in z.namelist() if n.startswith("binaries/")]
        z.extract(name, folder)
    return folder / name


def test_the_binary_needs_no_newer_glibc_than_documented(binary):
    """dlopen, dlsym and dlerror bound to their first versions (GLIBC_2.34 on this
    machine's glibc otherwise): on x86-64 the binary needs GLIBC_2.2.5 alone, every
    glibc, as docs/fmu.md states; objdump reads the same versions as parafmu's ELF
    reader."""
    require_glibc_and_objdump()
    required = elf.glibc_required(binary)
    assert required is not None
    if X86_64:
        assert version(required) <= version(documented_glibc()), elf.needed_versions(binary)
        assert elf.needed_versions(binary)["libc.so.6"] == ["GLIBC_2.2.5"]
    listed = objdump_glibc(binary)
    assert {"dlopen", "dlsym", "dlerror"} <= set(
        subprocess.run(["objdump", "-T", str(binary)], capture_output=True, text=True,
                       check=True).stdout.split())
    assert max(listed, key=version) == required


def test_the_binary_names_libdl_as_needed(binary):
    """A glibc older than 2.34 has dlopen in libdl.so.2: the binary names it."""
    require_glibc_and_objdump()
    out = subprocess.run(["objdump", "-p", str(binary)], capture_output=True, text=True,
                         check=True).stdout
    needed = re.findall(r"NEEDED\s+(\S+)", out)
    assert "libdl.so.2" in needed and "libc.so.6" in needed


def test_the_build_prints_the_glibc_the_binary_needs(tmp_path):
    require_glibc_and_objdump()
    line = compile_binary(tmp_path / "X.so", "X")
    figure = elf.glibc_required(tmp_path / "X.so").removeprefix("GLIBC_")
    assert line.startswith(f"X.so needs glibc >= {figure} (its newest symbol version")
    if X86_64:
        assert figure == documented_glibc()


def test_the_elf_reader_agrees_with_objdump():
    """On a program that needs many glibc versions (this Python), the reader finds the
    newest objdump lists; a file that is not ELF is refused."""
    require_glibc_and_objdump()
    program = Path(sys.executable).resolve()
    listed = objdump_glibc(program)
    needed = {v for versions in elf.needed_versions(program).values() for v in versions}
    assert set(listed) <= needed
    assert elf.glibc_required(program) == max(listed, key=version)
    with pytest.raises(ValueError, match="not an ELF file"):
        elf.needed_versions(ROOT / "README.md")


#: In a child process: an instance, one FMU state freed as FMI 2.0 asks (the address of
#: the host's variable), another freed as fmusim 0.0.x's --final-fmu-state-file does
#: (the state itself), then the instance stepped on and freed.
FREE_STATE = r"""
import ctypes, sys
from fmpy import extract, read_model_description
from parafmu.fmu_src.instance import Instance

messages = []
description = read_model_description(sys.argv[1])
inst = Instance(description, extract(sys.argv[1]), {}, "free",
                logger=lambda status, text: messages.append((status, text)))
slave = inst.slave
state = slave.getFMUstate()
slave.freeFMUstate(state)                         # fmi2FMUstate *, as FMI 2.0 says
print("cleared", state.value is None)
state = slave.getFMUstate()
raw = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)(
    ctypes.cast(slave.dll.fmi2FreeFMUstate, ctypes.c_void_p).value)
print("status", raw(slave.component, state.value))   # the state itself, as fmusim does
slave.doStep(0.0, 0.01)
print("stepped", slave.getReal([description.modelVariables[0].valueReference]))
inst.close()
print("warnings", [text for status, text in messages if status == 1])
"""


def test_a_state_freed_by_its_own_address_is_recognised(fmu):
    """fmusim 0.0.x calls fmi2FreeFMUstate with the state instead of its address: the
    binary recognises a state's header there, frees it with a warning and fmi2OK (a
    warning would end fmusim's run), where it crashed the host (free of the header's
    magic read as a pointer)."""
    run = subprocess.run([sys.executable, "-c", FREE_STATE, str(fmu)], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert "cleared True" in lines and "status 0" in lines
    assert any(line.startswith("stepped [") for line in lines)
    (warnings,) = [line for line in lines if line.startswith("warnings")]
    assert "fmi2FreeFMUstate: given the FMU state itself, not the address" in warnings
