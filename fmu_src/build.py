"""Build ``CapsuleParachutes.fmu``: the slave :mod:`.capsule_slave` with parafmu's FMI
binary (:mod:`.packaging`), and a copy of the model package as its resources.

The model description is written from the slave's declarations, with units on every
Real variable and the report's display units (ft, lbf, psf, deg, …).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..model.interface import variables
from ..model.jit import compile_core
from ..model.parameters import MAX_CHUTES, ChuteParameters, Parameters, describe_range
from . import packaging

HERE = Path(__file__).resolve().parent
MODEL_DIR = HERE.parent / "model"
MODEL_IDENTIFIER = "CapsuleParachutes"
#: Model modules the FMU does not need (case files and units need pint; files.py writes
#: the host's output files).
HOST_ONLY = {"cases.py", "units.py", "files.py"}
DESCRIPTION = ("Capsule-parachute descent dynamics (NESC parachute system identification "
               "verification cases); SI units")


def variable_units(n_chutes: int) -> dict[str, str]:
    """SI unit of every Real variable of the FMU, by name (from the interface's
    declaration, :func:`parafmu.model.interface.variables`)."""
    return {name: unit for name, _, kind, unit in variables(n_chutes) if kind == "Real"}


def accepted_ranges(n_chutes: int) -> dict[str, str]:
    """The accepted range of every scalar parameter of the FMU, by name, as the FMU's
    refusals state it (:func:`parafmu.model.parameters.describe_range`)."""
    defaults = Parameters(chutes=(ChuteParameters(),) * n_chutes)
    return {name: describe_range(meta) for name, meta, _ in defaults.named_values()}


def about(n_chutes: int) -> tuple[str, ...]:
    """The paragraphs of the FMU's documentation page under its description."""
    canopies = "chute[1]" if n_chutes == 1 else f"chute[1] .. chute[{n_chutes}]"
    return (
        f"Built for N = {n_chutes} parachute(s) ({canopies}), each a point mass on its "
        "riser to the capsule. Inputs: the wind wind.n|e|d [m/s], added to the wind "
        "field the parameters define. Outputs: positions, velocities, angles, riser "
        "tensions and loads. SI units, with the report's display units declared (Units, "
        "below). Every parameter has a default, its start value below: the system of "
        "NASA NESC's report Application of System Identification to Parachute Modeling "
        "(Vol. II, Appendix A.2).",
        "A parameter outside its accepted range (below) makes fmi2ExitInitializationMode "
        "return fmi2Error with a message naming it and the range. A step that would take "
        "the capsule to the ground (ground.altitude) or make a state or an output "
        "non-finite returns fmi2Discard: parafmu run shortens it to find the touchdown.",
        "The full guide (running case files through the FMU with parafmu run, the case-file "
        "keys, inflation and reefing, the co-simulation masters) is docs/fmu.md in "
        "parafmu's sources.")


def core_files() -> list[Path]:
    """The model's source files the FMU carries."""
    return [p for p in sorted(MODEL_DIR.glob("*.py")) if p.name not in HOST_ONLY]


def core_digest(files) -> str:
    """SHA-256 over the names and contents of the core's Python files."""
    digest = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.name):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def build_fmu(out_dir="dist", chutes: int = 2, progress=print) -> Path:
    """Build ``out_dir/CapsuleParachutes.fmu`` for ``chutes`` parachutes, and compile the
    numerical core it shares with this package (once per kernel sources, announced on
    stderr: see :mod:`parafmu.model.jit`).

    Parameters
    ----------
    out_dir : path
        Destination folder (created if needed).
    chutes : int
        Number of parachutes N (0 .. ``MAX_CHUTES``; 0: a free capsule, before
        deployment or after a cut-away), fixed in the FMU.
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    Path
        The FMU written.
    """
    import tempfile
    import shutil

    if not isinstance(chutes, int) or isinstance(chutes, bool) or not 0 <= chutes <= MAX_CHUTES:
        raise ValueError(f"--chutes = {chutes!r}: accepted an integer 0..{MAX_CHUTES} (0: a free capsule)")
    with tempfile.TemporaryDirectory(prefix="parafmu-core-") as tmp:
        core = Path(tmp)
        for path in core_files():
            shutil.copy2(path, core / path.name)
        digest = core_digest(core.glob("*.py"))
        progress(f"building {MODEL_IDENTIFIER}.fmu with {chutes} parachute(s), core {digest[:12]}")
        fmu = packaging.build(
            out_dir, model_identifier=MODEL_IDENTIFIER, slave_module=HERE / "capsule_slave.py",
            slave_class="CapsuleParachutesSlave", description=DESCRIPTION,
            helpers=(HERE / "core_cache.py",), resources={"parafmu_core": core},
            info={"chutes": chutes, "core_sha256": digest},
            default_experiment={"startTime": 0, "stopTime": 100, "stepSize": 0.01},
            about=about(chutes), accepted=accepted_ranges(chutes), progress=progress)
    # The FMU's copy shares the package's kernel cache: compiled now (announced on
    # stderr when the cache is cold), the FMU's first run loads them.
    compile_core()
    return fmu
