"""Build ``WindGust.fmu``, the wind source of the connected co-simulation examples.

The slave (:mod:`.wind_slave`) with parafmu's FMI binary (:mod:`.packaging`); its
model description carries units (m/s with the ft/s display unit, s), the outputs as
``InitialUnknowns`` and a ``DefaultExperiment``.
"""

from __future__ import annotations

from pathlib import Path

from . import packaging

HERE = Path(__file__).resolve().parent
MODEL_IDENTIFIER = "WindGust"


def build_wind_fmu(out_dir="dist", progress=lambda message: None) -> Path:
    """Build ``out_dir/WindGust.fmu`` and return its path."""
    progress(f"building {MODEL_IDENTIFIER}.fmu")
    return packaging.build(
        out_dir, model_identifier=MODEL_IDENTIFIER, slave_module=HERE / "wind_slave.py",
        slave_class="WindGustSlave",
        description=("Wind source: constant base wind plus a step at step_time, outputs "
                     "wind.n|e|d [m/s] for the CapsuleParachutes wind inputs"),
        default_experiment={"startTime": 0, "stopTime": 10, "stepSize": 0.01},
        progress=progress)


def main(argv=None) -> int:
    """``python -m parafmu.fmu_src.build_wind [OUT_DIR]``: build ``OUT_DIR/WindGust.fmu``
    (default ``dist``)."""
    return packaging.build_command(argv, module="build_wind", what="WindGust wind-source FMU",
                                   build_fmu=build_wind_fmu)


if __name__ == "__main__":
    raise SystemExit(main())
