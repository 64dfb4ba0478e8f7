"""Build ``YawDamper.fmu``, the controller of the yaw co-simulation example.

The slave (:mod:`.yaw_damper_slave`) with parafmu's FMI binary (:mod:`.packaging`); its
model description carries units (rad/s, N.m with the lbf.ft display unit, N.m.s/rad),
the output as ``Outputs`` and ``InitialUnknowns`` with its dependencies (on ``r``; in
initialization mode on ``r``, ``gain`` and ``moment_limit``) and a
``DefaultExperiment``.
"""

from __future__ import annotations

from pathlib import Path

from . import packaging
from .yaw_damper_slave import ACCEPTED

HERE = Path(__file__).resolve().parent
MODEL_IDENTIFIER = "YawDamper"
DESCRIPTION = ("Yaw-rate damper: input r [rad/s], output moment_z = -gain * r [N.m] "
               "clipped to +-moment_limit, for the CapsuleParachutes input "
               "capsule.moment_ext_z")
ABOUT = (
    "Connect the capsule's output capsule.r to the input r and the output moment_z to "
    "the capsule's input capsule.moment_ext_z: the loop stops a yaw spin. The output is "
    "a direct feedthrough of the input as last set (a read after a set sees it) and the "
    "damper has no state.",
    "gain and moment_limit must be finite and > 0: a refused value makes "
    "fmi2ExitInitializationMode return fmi2Error naming it and its range. A non-finite "
    "input r makes a read of moment_z answer fmi2Error and a step fmi2Discard.",
    "The co-simulation example (libcosim, an OSP system structure, the comparison with "
    "the loop's closed form) is in docs/fmu.md in parafmu's sources.")


def build_yaw_damper_fmu(out_dir="dist", progress=lambda message: None) -> Path:
    """Build ``out_dir/YawDamper.fmu`` and return its path."""
    progress(f"building {MODEL_IDENTIFIER}.fmu")
    return packaging.build(
        out_dir, model_identifier=MODEL_IDENTIFIER,
        slave_module=HERE / "yaw_damper_slave.py", slave_class="YawDamperSlave",
        description=DESCRIPTION,
        default_experiment={"startTime": 0, "stopTime": 10, "stepSize": 0.01},
        about=ABOUT, accepted=dict(ACCEPTED), progress=progress)


def main(argv=None) -> int:
    """``python -m parafmu.fmu_src.build_yaw_damper [OUT_DIR]``: build ``OUT_DIR/YawDamper.fmu``
    (default ``dist``)."""
    return packaging.build_command(argv, module="build_yaw_damper", what="YawDamper controller FMU",
                                   build_fmu=build_yaw_damper_fmu)


if __name__ == "__main__":
    raise SystemExit(main())
