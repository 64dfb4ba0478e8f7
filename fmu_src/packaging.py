"""Package a Python slave (:mod:`.fmi2`) as an FMI 2.0 co-simulation FMU.

The archive holds

* ``binaries/<platform>/<ID>.so``: parafmu's FMI binary (``c/parafmu_fmi2.c``),
  compiled here with the system's C compiler (``$CC``, else ``cc``, else ``gcc``);
* ``resources/parafmu_fmu/``: the FMU's Python package — the runtime (``fmi2.py``),
  the slave module and its helpers, ``parafmu_build.json`` (model identifier, GUID,
  slave module and class, and what the slave needs) and ``python.txt`` (the shared
  libpython of the Python that built the FMU, and its site folders: what the binary
  loads in a host that has no Python of its own);
* further resource folders the slave needs (the capsule's model copy);
* ``modelDescription.xml``, written from the slave's own declarations: every variable
  with its causality, variability, start value, description and unit; the
  ``UnitDefinitions`` (SI units with the report's display units, FMI 2.0:
  value_display = factor·value + offset) and one ``declaredType`` per quantity; the log
  categories; ``Outputs`` and ``InitialUnknowns``; a ``DefaultExperiment``;
* ``documentation/index.html``, from the same declarations (:mod:`.documentation`):
  what the FMU is, how to run it, its statuses, every variable, its units.

The archive is written to a temporary file and moved into place, so a failed build
never leaves a half-written FMU.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shlex
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..model import report_units
from . import documentation, elf, fmi2

HERE = Path(__file__).resolve().parent
C_SOURCE = HERE / "c" / "parafmu_fmi2.c"
PACKAGE = "parafmu_fmu"


def _version() -> str:
    """The installed distribution's version (pyproject.toml is its one source)."""
    from importlib import metadata
    try:
        return metadata.version("parafmu")
    except metadata.PackageNotFoundError:   # sources used without being installed
        return "0+unknown"


VERSION = _version()

# unit: (base-unit exponents, [(display name, factor)], quantity name), from the one
# table of report units (factor: display units per SI unit)
UNITS = {unit: (base, [(name, 1.0 / size) for name, size in displays], quantity)
         for unit, (quantity, base, displays) in report_units.UNITS.items()}
#: The binary's log categories (``CATEGORIES`` in ``c/parafmu_fmi2.c``).
LOG_CATEGORIES = (
    ("logStatusWarning", "warnings"),
    ("logStatusDiscard", "refused steps (fmi2Discard) and why"),
    ("logStatusError", "errors (always reported)"),
    ("logStatusFatal", "fatal errors (always reported)"),
    ("logCalls", "every FMI call"),
    ("logAll", "everything else"),
)


#: The ``CoSimulation`` element's capabilities (beside ``modelIdentifier``).
CO_SIMULATION = {
    "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"}


class BuildError(RuntimeError):
    """The FMU could not be built (compiler missing or failing, no shared libpython)."""


def platform_folder() -> str:
    """FMI 2.0 binaries folder of this platform."""
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}[platform.system()]
    return system + ("64" if sys.maxsize > 2**32 else "32")


def libpython() -> str:
    """Path of this Python's shared library (what C hosts load)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sys.base_prefix + "/lib"):
        if folder and (Path(folder) / name).exists():
            return str(Path(folder) / name)
    return ""


def python_record() -> str:
    """``python.txt``: libpython, the Python's home (``sys.base_prefix``), then the
    folders where numpy, scipy, numba live."""
    folders = []
    for folder in [*site.getsitepackages(), sysconfig.get_paths()["purelib"],
                   sysconfig.get_paths()["platlib"]]:
        if folder not in folders and Path(folder).is_dir():
            folders.append(folder)
    return "\n".join([libpython(), sys.base_prefix, *folders]) + "\n"


def c_compiler() -> list[str]:
    """The system's C compiler as a command: ``$CC`` (split as a shell would) when set,
    else ``cc`` or ``gcc`` on PATH. Raises :class:`BuildError` naming what was tried.

    parafmu compiles the FMU's binary with it, and its own C host
    (:mod:`.chost`) and the benchmarks' C loops."""
    if os.environ.get("CC"):
        command = shlex.split(os.environ["CC"])
        if command and shutil.which(command[0]):
            return command
        raise BuildError(f"the C compiler CC={os.environ['CC']!r} was not found")
    for name in ("cc", "gcc"):
        path = shutil.which(name)
        if path:
            return [path]
    raise BuildError("no C compiler found (tried $CC, cc and gcc on PATH): parafmu compiles "
                     "the FMU's binary with one (Debian: apt-get install gcc)")


#: Linker flags naming libdl.so.2 as a needed library on glibc. The binary binds dlopen,
#: dlsym and dlerror to their first versions (``c/parafmu_fmi2.c``), which a glibc older
#: than 2.34 keeps in libdl.so.2 (a newer one in libc, with an empty libdl.so.2 kept for
#: such binaries); ``-ldl`` alone names no library on a glibc >= 2.34.
GLIBC_LIBDL = ("-Wl,--push-state,--no-as-needed", "-l:libdl.so.2", "-Wl,--pop-state")


def compile_binary(target: Path, model_identifier: str) -> str:
    """Compile the FMI binary to ``target`` (a shared library); return a line saying
    the oldest glibc it loads on (the newest ``GLIBC_*`` symbol version it needs, read
    from the file: :mod:`.elf`), or that it needs none."""
    compiler = c_compiler()
    command = [*compiler, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden",
               "-Wall", "-Wextra", "-Wno-format-truncation",
               f'-DPARAFMU_MODEL_IDENTIFIER="{model_identifier}"', "-o", str(target),
               str(C_SOURCE), "-ldl", "-lm", "-lpthread"]
    glibc = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"
    run = subprocess.run(command + list(GLIBC_LIBDL if glibc else ()), capture_output=True,
                         text=True)
    note = ""
    if run.returncode != 0 and glibc:   # a linker that cannot find libdl.so.2 by name
        retry = subprocess.run(command, capture_output=True, text=True)
        if retry.returncode == 0:
            run, note = retry, " (libdl.so.2 not found by the linker: not named as needed)"
    if run.returncode != 0:
        raise BuildError(f"compiling the FMU's binary failed:\n{' '.join(command)}\n"
                         f"{run.stdout}{run.stderr}")
    if not glibc:
        return f"{target.name}: not built against glibc"
    required = elf.glibc_required(target)
    if required is None:
        return f"{target.name} needs no glibc symbol version{note}"
    return (f"{target.name} needs glibc >= {required.split('_', 1)[1]} "
            f"(its newest symbol version, {required}){note}")


def _guid(files: list[Path], description: bytes) -> str:
    digest = hashlib.sha256(description)
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"


def model_description(slave: fmi2.Fmi2Slave, *, model_identifier: str, guid: str,
                      description: str, default_experiment: dict) -> bytes:
    """``modelDescription.xml`` of ``slave``'s declarations."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_identifier, "guid": guid,
        "description": description, "author": "parafmu developers", "version": VERSION,
        "license": "MIT", "generationTool": f"parafmu {VERSION}",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": model_identifier, **CO_SIMULATION})
    used = sorted({v.unit for v in slave.variables if v.type == "Real" and v.unit},
                  key=list(UNITS).index)
    if used:
        unit_defs = ET.SubElement(root, "UnitDefinitions")
        type_defs = ET.SubElement(root, "TypeDefinitions")
        for unit in used:
            base, displays, quantity = UNITS[unit]
            element = ET.SubElement(unit_defs, "Unit", name=unit)
            ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in base.items()})
            for name, factor in displays:
                ET.SubElement(element, "DisplayUnit", name=name, factor=repr(factor))
            attrs = {"quantity": quantity, "unit": unit}
            if displays:
                attrs["displayUnit"] = displays[0][0]
            ET.SubElement(ET.SubElement(type_defs, "SimpleType", name=quantity), "Real", attrs)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment", {k: repr(float(v)) for k, v in default_experiment.items()})
    variables = ET.SubElement(root, "ModelVariables")
    for v in slave.variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.initial:
            attrs["initial"] = v.initial
        element = ET.SubElement(variables, "ScalarVariable", attrs)
        typed = {}
        if v.type == "Real" and v.unit:
            typed = {"declaredType": UNITS[v.unit][2], "unit": v.unit}
        if v.start is not None:
            typed["start"] = documentation.start_text(v)
        ET.SubElement(element, v.type, typed)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in slave.variables if v.causality == "output"]
    for tag, knowns in (("Outputs", ("input",)), ("InitialUnknowns", ("input", "parameter"))):
        group = ET.SubElement(structure, tag)
        for v in outputs:
            ET.SubElement(group, "Unknown", index=str(v.vr + 1),
                          **_dependencies(slave, v, knowns))
    xml = minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(
        indent="  ", encoding="UTF-8")
    return b"\n".join(line for line in xml.splitlines() if line.strip()) + b"\n"


def _dependencies(slave: fmi2.Fmi2Slave, output: fmi2.Variable, knowns: tuple) -> dict:
    """The ``dependencies`` and ``dependenciesKind`` attributes of an output's
    ``Unknown`` (none where its :attr:`~.fmi2.Variable.depends_on` is not stated): the
    variables it depends on whose causality is one of ``knowns``, by ScalarVariable
    index (1-based, ascending), each ``dependent`` (no particular structure). FMI 2.0
    section 2.2.8: at communication points the knowns are the inputs, in initialization
    mode the inputs and the variables with initial = exact (the parameters)."""
    if output.depends_on is None:
        return {}
    indices = []
    for name in output.depends_on:
        known = slave.by_name.get(name)
        if known is None or known.causality not in ("input", "parameter"):
            what = ("not a variable" if known is None else
                    f"{'an' if known.causality[0] in 'aeiou' else 'a'} {known.causality}")
            raise ValueError(f"{output.name} depends on {name}, which is {what}: accepted "
                             f"the names of inputs and parameters")
        if known.causality in knowns:
            indices.append(known.vr + 1)
    indices = sorted(set(indices))
    return {"dependencies": " ".join(map(str, indices)),
            "dependenciesKind": " ".join(["dependent"] * len(indices))}


def _staged_slave(package: Path, module: str, cls: str, resources: str) -> fmi2.Fmi2Slave:
    """An instance of the slave class from the staged package (as the FMU loads it)."""
    import importlib
    import importlib.util

    name = f"_parafmu_fmu_build_{uuid.uuid4().hex}"
    spec = importlib.util.spec_from_file_location(
        name, package / "__init__.py", submodule_search_locations=[str(package)])
    sys.modules[name] = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(sys.modules[name])
        slave = getattr(importlib.import_module(f"{name}.{module}"), cls)("build", resources, False)
    finally:
        for loaded in [m for m in sys.modules if m == name or m.startswith(name + ".")]:
            del sys.modules[loaded]
    return slave


def build(out_dir, *, model_identifier: str, slave_module: Path, slave_class: str,
          description: str, helpers: tuple[Path, ...] = (), resources: dict | None = None,
          info: dict | None = None, default_experiment: dict | None = None,
          about: tuple[str, ...] = (), accepted: dict | None = None,
          progress=lambda message: None) -> Path:
    """Build ``out_dir/<model_identifier>.fmu`` from a slave class.

    Parameters
    ----------
    slave_module : Path
        The slave's source file (beside :mod:`.fmi2`, importing it relatively).
    slave_class : str
        Its class name.
    helpers : tuple of Path
        Other modules of the FMU's package the slave imports relatively.
    resources : dict
        Further resource folders: name → source folder (its ``*.py`` files are copied).
    info : dict
        Extra entries of ``parafmu_build.json`` the slave reads.
    default_experiment : dict
        ``startTime``, ``stopTime``, ``stepSize`` [s].
    about : tuple of str
        Paragraphs of ``documentation/index.html`` under the description.
    accepted : dict
        Variable name → its accepted range (text), for ``documentation/index.html``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="parafmu-build-") as tmp:
        stage = Path(tmp) / "fmu"
        package = stage / "resources" / PACKAGE
        package.mkdir(parents=True)
        (package / "__init__.py").write_text(
            f'"""The Python package of the {model_identifier} FMU (see fmi2.py)."""\n')
        for source in (HERE / "fmi2.py", slave_module, *helpers):
            shutil.copy2(source, package / Path(source).name)
        record_text = python_record()
        (package / "python.txt").write_text(record_text)
        for name, folder in (resources or {}).items():
            target = stage / "resources" / name
            target.mkdir()
            for path in sorted(Path(folder).glob("*.py")):
                shutil.copy2(path, target / path.name)
        record = {"model_identifier": model_identifier, "module": Path(slave_module).stem,
                  "class": slave_class, "guid": "", **(info or {})}
        build_file = package / fmi2.BUILD_FILE
        build_file.write_text(json.dumps(record, indent=1))
        # the declarations: the slave itself, run from the staged resources
        slave = _staged_slave(package, Path(slave_module).stem, slave_class,
                              str(stage / "resources"))
        experiment = default_experiment or {"startTime": 0, "stopTime": 10, "stepSize": 0.01}
        draft = model_description(slave, model_identifier=model_identifier, guid="",
                                  description=description, default_experiment=experiment)
        files = sorted(p for p in (stage / "resources").rglob("*") if p.is_file())
        record["guid"] = _guid(files, draft + C_SOURCE.read_bytes())
        build_file.write_text(json.dumps(record, indent=1))
        (stage / "modelDescription.xml").write_bytes(model_description(
            slave, model_identifier=model_identifier, guid=record["guid"],
            description=description, default_experiment=experiment))
        binaries = stage / "binaries" / platform_folder()
        binaries.mkdir(parents=True)
        progress(f"compiling the FMI binary of {model_identifier}")
        binary_note = compile_binary(binaries / f"{model_identifier}.so", model_identifier)
        progress(binary_note)
        page = stage / documentation.PATH
        page.parent.mkdir()
        page.write_bytes(documentation.index_html(
            slave, model_identifier=model_identifier, description=description,
            guid=record["guid"], version=VERSION, default_experiment=experiment,
            units=UNITS, log_categories=LOG_CATEGORIES, platform=platform_folder(),
            binary_note=binary_note, python_record=record_text, capabilities=CO_SIMULATION,
            about=about, accepted=accepted))
        archive = Path(tmp) / f"{model_identifier}.fmu"
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zout:
            for path in sorted(p for p in stage.rglob("*") if p.is_file()):
                if "__pycache__" not in path.parts:
                    zout.write(path, path.relative_to(stage).as_posix())
        partial = out_dir / f".{model_identifier}.fmu.partial"
        shutil.copy2(archive, partial)
        target = out_dir / f"{model_identifier}.fmu"
        os.replace(partial, target)
    progress(f"wrote {target}")
    return target


def build_command(argv, *, module: str, what: str, build_fmu) -> int:
    """``python -m parafmu.fmu_src.<module> [OUT_DIR]`` of a small FMU: build it into
    OUT_DIR (default ``dist``) with ``build_fmu(out_dir, progress=print)``; ``what``
    names it in the help."""
    import argparse

    parser = argparse.ArgumentParser(prog=f"python -m parafmu.fmu_src.{module}",
                                     description=f"Build the {what}.")
    parser.add_argument("out_dir", nargs="?", default="dist", help="destination folder")
    args = parser.parse_args(argv)
    build_fmu(args.out_dir, progress=print)
    return 0
