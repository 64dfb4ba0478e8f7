"""Build ``CapsuleParachutes.fmu`` with pythonfmu and complete its model description.

pythonfmu 0.7 writes variables without units and no ``InitialUnknowns``; after it has
built the archive this module rewrites ``modelDescription.xml`` with

* ``UnitDefinitions``: every SI unit used, with its base-unit exponents and display
  units in the report's units (ft, lbf, psf, deg, …; FMI 2.0:
  value_display = factor·value + offset),
* ``TypeDefinitions``: one ``declaredType`` per quantity (Length, Velocity, …), and
  ``declaredType`` plus ``unit`` on every Real variable,
* ``ModelStructure/InitialUnknowns`` listing every output (outputs are
  ``initial="calculated"``: their values follow from the parameters),
* a ``DefaultExperiment``.

The archive is written to a temporary file and moved into place, so a failed build
never leaves a half-written FMU.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..model.outputs import output_names
from ..model.parameters import TABLES, ChuteParameters, Parameters

HERE = Path(__file__).resolve().parent
MODEL_DIR = HERE.parent / "model"
SLAVE = HERE / "parafmu_capsule_slave.py"
SLAVE_IMPL = HERE / "parafmu_capsule_impl.py"
MODEL_IDENTIFIER = "CapsuleParachutes"
#: Model modules the FMU does not need (case files and units need pint).
HOST_ONLY = {"cases.py", "units.py"}

# unit: (base-unit exponents, [(display name, factor)], quantity name)
FT, LBF, G0 = 0.3048, 4.4482216152605, 9.80665
UNITS = {
    "m": ({"m": 1}, [("ft", 1 / FT)], "Length"),
    "m2": ({"m": 2}, [("ft2", 1 / FT**2)], "Area"),
    "m/s": ({"m": 1, "s": -1}, [("ft/s", 1 / FT)], "Velocity"),
    "m/s2": ({"m": 1, "s": -2}, [("ft/s2", 1 / FT)], "Acceleration"),
    "kg": ({"kg": 1}, [("lb", G0 / LBF), ("slug", FT / LBF)], "Mass"),
    "N": ({"kg": 1, "m": 1, "s": -2}, [("lbf", 1 / LBF)], "Force"),
    "N/m": ({"kg": 1, "s": -2}, [("lbf/ft", FT / LBF)], "Stiffness"),
    "N.s/m": ({"kg": 1, "s": -1}, [("lbf.s/ft", FT / LBF)], "Damping"),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, [("psf", FT**2 / LBF)], "Pressure"),
    "kg/m3": ({"kg": 1, "m": -3}, [("slug/ft3", FT**4 / LBF)], "Density"),
    "1/m": ({"m": -1}, [("1/ft", FT)], "InverseLength"),
    "rad": ({"rad": 1}, [("deg", 180.0 / 3.141592653589793)], "Angle"),
    "rad/s": ({"rad": 1, "s": -1}, [("deg/s", 180.0 / 3.141592653589793)], "AngularVelocity"),
    "1/rad": ({"rad": -1}, [("1/deg", 3.141592653589793 / 180.0)], "PerAngle"),
    "s": ({"s": 1}, [], "Time"),
    "1": ({}, [], "Coefficient"),
}


def variable_units(n_chutes: int) -> dict[str, str]:
    """SI unit of every Real variable of the FMU, by name (from the declarations)."""
    defaults = Parameters(chutes=(ChuteParameters(),) * n_chutes)
    units = {name: meta["unit"] for name, meta, _ in defaults.named_values()
             if meta["kind"] == "real"}
    for name, (capacity, columns) in TABLES.items():
        units.update({f"{name}[{k}].{column}": unit for k in range(1, capacity + 1)
                      for column, unit, _ in columns})
    units.update({f"wind.{a}": "m/s" for a in "ned"})
    units.update({name: unit for name, unit, _ in output_names(n_chutes)})
    return units


def core_digest(folder: Path) -> str:
    """SHA-256 over the names and contents of the core's Python files."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def build_fmu(out_dir="dist", chutes: int = 2, progress=print) -> Path:
    """Build ``out_dir/CapsuleParachutes.fmu`` for ``chutes`` parachutes.

    Parameters
    ----------
    out_dir : path
        Destination folder (created if needed).
    chutes : int
        Number of parachutes N (1..16), fixed in the FMU.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    Path
        The FMU written.
    """
    from pythonfmu.builder import FmuBuilder

    if not isinstance(chutes, int) or not 1 <= chutes <= 16:
        raise ValueError(f"--chutes = {chutes!r}: accepted an integer 1..16")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="parafmu-build-") as tmp:
        tmp = Path(tmp)
        core = tmp / "parafmu_core"
        core.mkdir()
        for path in sorted(MODEL_DIR.glob("*.py")):
            if path.name not in HOST_ONLY:
                shutil.copy2(path, core / path.name)
        digest = core_digest(core)
        build_file = tmp / "parafmu_build.json"
        build_file.write_text(json.dumps({"chutes": chutes, "core_sha256": digest}, indent=1))
        progress(f"building {MODEL_IDENTIFIER}.fmu with {chutes} parachute(s), core {digest[:12]}")
        staged = Path(FmuBuilder.build_FMU(
            SLAVE, dest=tmp / f"{MODEL_IDENTIFIER}.fmu",
            project_files=[core, build_file, SLAVE_IMPL],
            canGetAndSetFMUstate=True, canSerializeFMUstate=True))
        final_tmp = tmp / "final.fmu"
        _complete_description(staged, final_tmp, chutes)
        target = out_dir / f"{MODEL_IDENTIFIER}.fmu"
        shutil.copy2(final_tmp, out_dir / f".{MODEL_IDENTIFIER}.fmu.partial")
        os.replace(out_dir / f".{MODEL_IDENTIFIER}.fmu.partial", target)
    progress(f"wrote {target}")
    return target


def _complete_description(source: Path, target: Path, chutes: int) -> None:
    rewrite_description(source, target, lambda root: _add_units(root, chutes))


def rewrite_description(source: Path, target: Path, edit) -> None:
    """Copy the FMU archive ``source`` to ``target`` with ``edit(root)`` applied to its
    ``modelDescription.xml`` (an ElementTree root, changed in place)."""
    with zipfile.ZipFile(source) as zin:
        root = ET.fromstring(zin.read("modelDescription.xml"))
        edit(root)
        xml = minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(
            indent="  ", encoding="UTF-8")
        xml = b"\n".join(line for line in xml.splitlines() if line.strip())
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = xml if item.filename == "modelDescription.xml" else zin.read(item)
                zout.writestr(item, data)


def _add_units(root: ET.Element, chutes: int) -> None:
    units = variable_units(chutes)
    used = sorted({units[v.get("name")] for v in root.iter("ScalarVariable")
                   if v.find("Real") is not None}, key=list(UNITS).index)
    position = list(root).index(root.find("CoSimulation")) + 1
    unit_defs = ET.Element("UnitDefinitions")
    type_defs = ET.Element("TypeDefinitions")
    for unit in used:
        base, displays, quantity = UNITS[unit]
        element = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in base.items()})
        for name, factor in displays:
            ET.SubElement(element, "DisplayUnit", name=name, factor=repr(factor))
        simple = ET.SubElement(type_defs, "SimpleType", name=quantity)
        attrs = {"quantity": quantity, "unit": unit}
        if displays:
            attrs["displayUnit"] = displays[0][0]
        ET.SubElement(simple, "Real", attrs)
    root.insert(position, unit_defs)
    root.insert(position + 1, type_defs)
    for variable in root.iter("ScalarVariable"):
        real = variable.find("Real")
        if real is not None:
            unit = units[variable.get("name")]
            real.set("declaredType", UNITS[unit][2])
            real.set("unit", unit)
    if root.find("DefaultExperiment") is None:
        experiment = ET.Element("DefaultExperiment", startTime="0", stopTime="100",
                                stepSize="0.01")
        root.insert(list(root).index(root.find("ModelVariables")), experiment)
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for unknown in outputs:
        ET.SubElement(initial, "Unknown", index=unknown.get("index"))
