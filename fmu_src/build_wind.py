"""Build ``WindGust.fmu``, the wind source of the connected co-simulation examples.

The slave (:mod:`parafmu_wind_slave`) is built with pythonfmu; as for the capsule FMU
(:mod:`.build`) the model description is then completed:

* ``UnitDefinitions`` (m/s with the ft/s display unit, s) and ``unit`` on every
  variable,
* ``ModelStructure/InitialUnknowns`` listing the outputs (they are
  ``initial="calculated"``: their values follow from the parameters, and FMI 2.0 then
  requires them among the initial unknowns; pythonfmu writes none),
* a ``DefaultExperiment``.

The archive is written to a temporary file and moved into place.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from xml.etree import ElementTree as ET

from .build import rewrite_description

HERE = Path(__file__).resolve().parent
SLAVE = HERE / "parafmu_wind_slave.py"
MODEL_IDENTIFIER = "WindGust"
FT = 0.3048
UNITS = {
    "m/s": ({"m": 1, "s": -1}, [("ft/s", 1 / FT)]),
    "s": ({"s": 1}, []),
}


def variable_unit(name: str) -> str:
    """SI unit of a variable of the wind FMU."""
    return "s" if name == "step_time" else "m/s"


def build_wind_fmu(out_dir="dist", progress=lambda message: None) -> Path:
    """Build ``out_dir/WindGust.fmu`` and return its path."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="parafmu-wind-build-") as tmp:
        tmp = Path(tmp)
        progress(f"building {MODEL_IDENTIFIER}.fmu")
        staged = Path(FmuBuilder.build_FMU(SLAVE, dest=tmp / f"{MODEL_IDENTIFIER}.fmu"))
        final_tmp = tmp / "final.fmu"
        _complete_description(staged, final_tmp)
        partial = out_dir / f".{MODEL_IDENTIFIER}.fmu.partial"
        shutil.copy2(final_tmp, partial)
        target = out_dir / f"{MODEL_IDENTIFIER}.fmu"
        os.replace(partial, target)
    progress(f"wrote {target}")
    return target


def _complete_description(source: Path, target: Path) -> None:
    rewrite_description(source, target, _complete)


def _complete(root: ET.Element) -> None:
    unit_defs = ET.Element("UnitDefinitions")
    for unit, (base, displays) in UNITS.items():
        element = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in base.items()})
        for name, factor in displays:
            ET.SubElement(element, "DisplayUnit", name=name, factor=repr(factor))
    root.insert(list(root).index(root.find("CoSimulation")) + 1, unit_defs)
    for variable in root.iter("ScalarVariable"):
        variable.find("Real").set("unit", variable_unit(variable.get("name")))
    if root.find("DefaultExperiment") is None:
        experiment = ET.Element("DefaultExperiment", startTime="0", stopTime="10",
                                stepSize="0.01")
        root.insert(list(root).index(root.find("ModelVariables")), experiment)
    structure = root.find("ModelStructure")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for unknown in structure.find("Outputs"):
        ET.SubElement(initial, "Unknown", index=unknown.get("index"))


def main(argv=None) -> int:
    """``python -m parafmu.fmu_src.build_wind [OUT_DIR]``: build ``OUT_DIR/WindGust.fmu``
    (default ``dist``)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m parafmu.fmu_src.build_wind",
                                     description="Build the WindGust wind-source FMU.")
    parser.add_argument("out_dir", nargs="?", default="dist", help="destination folder")
    args = parser.parse_args(argv)
    build_wind_fmu(args.out_dir, progress=print)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
