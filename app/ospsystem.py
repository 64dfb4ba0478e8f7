"""A reusable OSP system structure: wind source FMU → capsule FMU, with a case's values.

:func:`write_osp_system` writes an ``OspSystemStructure.xml`` (DNV Open Simulation
Platform, schema ``OspSystemStructure.xsd`` version 0.1) with

* ``StartTime``, ``EndTime`` (the case's stop time), ``BaseStepSize`` (the case's
  communication step) and ``Algorithm`` ``fixedStep``,
* two ``Simulator`` elements, ``capsule`` and ``wind``, whose ``source`` is the FMU's
  path relative to the file's folder, each with the case's start values as
  ``InitialValues`` (typed ``Real``/``Integer``/``Boolean`` as the FMU declares them),
* three ``VariableConnection``\\ s ``wind.wind.n|e|d`` → ``capsule.wind.n|e|d``.

The case's constant and step wind is produced by the wind source (its ``base_*``,
``step_*`` and ``step_time``) and removed from the capsule's wind-field parameters, as
in :func:`parafmu.app.masters.build_system`. Any OSP tool reads the file: libcosim
(``cosim run OspSystemStructure.xml`` or ``CosimExecution.from_osp_config_file``), the
OSP GUI, or :func:`run_osp_system` here. Copy the file with the two FMUs beside it (or
keep the relative paths) to move the system elsewhere.

:func:`write_system` and :func:`run_system_file` do the same for any system of
:class:`parafmu.app.masters.System` (the yaw-damper loop of :mod:`.yaw_control`).
"""

from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import quote
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..model.files import atomic_file
from .masters import (MasterError, _libcosim, _libcosim_error, _recorded,
                      build_system, preflight, run_libcosim_execution)

NAMESPACE = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_XML_TYPE = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}


def _value_text(kind: str, value) -> str:
    if kind == "Real":
        return repr(float(value))          # shortest text that reads back exactly
    if kind == "Integer":
        return str(int(value))
    return "true" if value else "false"


def write_osp_system(path, capsule_fmu, wind_fmu, case) -> Path:
    """Write the connected system for ``case`` to ``path`` (an ``.xml`` file name, or a
    folder that receives ``OspSystemStructure.xml``); returns the file written."""
    return write_system(path, build_system(case, capsule_fmu, wind_fmu))


def write_system(path, system) -> Path:
    """Write ``system`` (:class:`parafmu.app.masters.System`: its models with their
    start values, its connections, its case's stop time and step) to ``path`` (an
    ``.xml`` file name, or a folder that receives ``OspSystemStructure.xml``); returns
    the file written."""
    path = Path(path)
    if path.suffix.lower() != ".xml":
        path = path / "OspSystemStructure.xml"
    path.parent.mkdir(parents=True, exist_ok=True)
    case = system.case
    ET.register_namespace("", NAMESPACE)
    q = lambda tag: f"{{{NAMESPACE}}}{tag}"  # noqa: E731
    root = ET.Element(q("OspSystemStructure"), version="0.1")
    ET.SubElement(root, q("StartTime")).text = "0.0"
    ET.SubElement(root, q("EndTime")).text = repr(float(case.stop_time))
    ET.SubElement(root, q("BaseStepSize")).text = repr(float(case.step))
    ET.SubElement(root, q("Algorithm")).text = "fixedStep"
    simulators = ET.SubElement(root, q("Simulators"))
    for model in system.models:
        source = os.path.relpath(model.path.resolve(), path.parent.resolve())
        element = ET.SubElement(simulators, q("Simulator"), name=model.name,
                                source=quote(Path(source).as_posix()))
        initial = ET.SubElement(element, q("InitialValues"))
        for name in model.values:
            kind = model.types[name]
            if kind not in _XML_TYPE:
                raise MasterError(f"{model.name}.{name}: unsupported type {kind}")
            item = ET.SubElement(initial, q("InitialValue"), variable=name)
            ET.SubElement(item, q(_XML_TYPE[kind]), value=_value_text(kind, model.values[name]))
    connections = ET.SubElement(root, q("Connections"))
    for source, output, sink, input_ in system.connections:
        connection = ET.SubElement(connections, q("VariableConnection"))
        ET.SubElement(connection, q("Variable"), simulator=source, name=output)
        ET.SubElement(connection, q("Variable"), simulator=sink, name=input_)
    text = minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(
        indent="  ", encoding="utf-8")
    with atomic_file(path, "wb") as out:
        out.write(text)
    return path


def run_osp_system(osp_path, case, capsule_fmu, wind_fmu, output=None):
    """Load ``osp_path`` with libcosim and run it over ``case``'s time grid; returns the
    capsule's outputs like :func:`parafmu.app.masters.run_case_libcosim`.

    The FMU paths and ``case`` give what the file is expected to hold: after the run the
    start values libcosim applied are read back and compared with them, and the
    initialisation is checked in advance (:func:`parafmu.app.masters.preflight`).
    """
    system = build_system(case, capsule_fmu, wind_fmu)
    names, recorded = _recorded(system, output)
    preflight(system)
    return run_system_file(osp_path, system, names, recorded)


def run_system_file(osp_path, system, names, recorded):
    """Load ``osp_path`` with libcosim and run it as ``system`` (what the file is
    expected to hold, checked in advance with its preflight): the capsule's variables
    ``recorded``, returned as ``names`` (:func:`parafmu.app.masters.run_libcosim_execution`);
    after the run the start values libcosim applied are compared with the system's."""
    execution_mod, _, _, _ = _libcosim()
    try:
        execution = execution_mod.CosimExecution.from_osp_config_file(str(osp_path))
    except AssertionError as exc:
        raise MasterError(f"libcosim cannot load {osp_path}: {_libcosim_error()}") from exc
    if execution.num_slaves() != len(system.models):
        raise MasterError(f"{osp_path}: {execution.num_slaves()} simulators, expected "
                          f"{len(system.models)} "
                          f"({', '.join(m.name for m in system.models)})")
    try:
        return run_libcosim_execution(execution, system, names, recorded, system.models)
    finally:
        del execution


def main(argv=None) -> int:
    """``python -m parafmu.app.ospsystem CASE OUT [--capsule FMU] [--wind FMU]``."""
    import argparse

    from ..model.cases import load_case

    parser = argparse.ArgumentParser(
        prog="python -m parafmu.app.ospsystem",
        description="Write the OSP system structure wind source → capsule for a case.")
    parser.add_argument("case", help="case file (cases/*.toml)")
    parser.add_argument("out", help="OspSystemStructure.xml path, or a folder for it")
    parser.add_argument("--capsule", default="dist/CapsuleParachutes.fmu", help="capsule FMU")
    parser.add_argument("--wind", default="dist/WindGust.fmu", help="wind-source FMU")
    args = parser.parse_args(argv)
    print(write_osp_system(args.out, args.capsule, args.wind, load_case(args.case)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
