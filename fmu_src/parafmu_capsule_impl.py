"""The FMI 2.0 co-simulation slave of ``CapsuleParachutes``: a thin shell over the model.

Loaded once per process by the FMU's entry module (``parafmu_capsule_slave.py``).

The equations live in the model package (``parafmu.model``); this file only maps FMI
variables to its parameter object, inputs and output vector. The FMU carries its own
copy of the model package in ``resources/parafmu_core`` and loads it by path under a
name derived from its content hash, so a host module called ``model`` (or another
parafmu version) can neither shadow it nor be shadowed by it. The copy is first
placed in a per-user cache folder named by that hash (``$PARAFMU_CACHE_DIR``, else
``$XDG_CACHE_HOME/parafmu``, else ``~/.cache/parafmu``), so that the compiled kernels
are cached across runs and processes; where that folder cannot be written the copy in
``resources`` is used directly (and compiled on every new extraction).

Variables (SI units): every parameter of ``parafmu.model.parameters`` under its
structured name (``capsule.mass``, ``chute[1].area``, ``init.h`` …), the wind inputs
``wind.n|e|d`` and the outputs of ``parafmu.model.outputs``.

Errors: a parameter out of range is reported at ``fmi2ExitInitializationMode`` with an
error message naming it and its accepted range, and puts the instance in its error
state: every ``fmi2DoStep`` is then refused (fmi2Discard). It does not raise, because
pythonfmu 0.7 turns a Python exception into fmi2Fatal and freeing such an instance
corrupts the host's memory. A step that would leave the domain (ground reached,
non-finite state) returns fmi2Discard with a log message and leaves the state at the
start of the step.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

CORE_FOLDER = "parafmu_core"
#: Largest number of RK4 substeps one doStep may take (about a minute of work).
MAX_SUBSTEPS = 1e7
BUILD_FILE = "parafmu_build.json"


def _cache_root() -> Path:
    if os.environ.get("PARAFMU_CACHE_DIR"):
        return Path(os.environ["PARAFMU_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "parafmu"


def _stable_copy(source: Path, digest: str) -> Path:
    """The core folder in the per-user cache (created once), or ``source`` itself."""
    target = _cache_root() / f"fmu-core-{digest[:16]}" / CORE_FOLDER
    if target.is_dir():
        return target
    try:
        target.parent.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=target.parent.parent))
        shutil.copytree(source, staging / CORE_FOLDER)
        try:
            os.replace(staging, target.parent)
        except OSError:  # another process won the race: use its copy
            shutil.rmtree(staging, ignore_errors=True)
        return target if target.is_dir() else source
    except OSError:
        return source


def load_core(resources: str, digest: str):
    """Import the FMU's own model package by path, under a content-derived name."""
    name = f"_parafmu_core_{digest[:16]}"
    if name in sys.modules:
        return sys.modules[name]
    for needed in ("numpy", "scipy"):
        if importlib.util.find_spec(needed) is None:
            raise ImportError(
                f"the CapsuleParachutes FMU runs in the host's Python and needs {needed} "
                f"there (with numpy and scipy; numba makes it fast): {sys.executable} "
                f"(Python {sys.version.split()[0]}) has no {needed}")
    folder = _stable_copy(Path(resources) / CORE_FOLDER, digest)
    spec = importlib.util.spec_from_file_location(
        name, folder / "__init__.py", submodule_search_locations=[str(folder)])
    package = importlib.util.module_from_spec(spec)
    sys.modules[name] = package
    spec.loader.exec_module(package)
    return package


class CapsuleParachutesSlave(Fmi2Slave):
    """Capsule under N main parachutes: descent, swing and flyout dynamics."""

    author = "parafmu developers"
    description = ("Capsule-parachute descent dynamics (NESC parachute system "
                   "identification verification cases); SI units")
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        build = json.loads((Path(self.resources) / BUILD_FILE).read_text())
        core = load_core(self.resources, build["core_sha256"])
        self._params_mod = importlib.import_module(core.__name__ + ".parameters")
        outputs = importlib.import_module(core.__name__ + ".outputs")
        self._sim_mod = importlib.import_module(core.__name__ + ".simulation")
        self.n_chutes = int(build["chutes"])
        pm = self._params_mod
        defaults = pm.Parameters(chutes=(pm.ChuteParameters(),) * self.n_chutes)
        self._defaults = defaults
        self._values: dict = {}
        self._meta: dict = {}
        for name, meta, value in defaults.named_values():
            self._register_parameter(name, meta, value)
        self._tables, self._table_points = {}, {}
        for prefix, (capacity, columns) in pm.TABLES.items():
            self._register_table(prefix, capacity, columns)
        self._wind = [0.0, 0.0, 0.0]
        for k, axis in enumerate("ned"):
            self.register_variable(Real(
                f"wind.{axis}", causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous, start=0.0,
                description=f"external wind (air velocity), {'North East Down'.split()[k]} [m/s]",
                getter=lambda k=k: self._wind[k], setter=lambda v, k=k: self._set_wind(k, v)))
        self._output_rows = outputs.output_names(self.n_chutes)
        self._y = [0.0] * len(self._output_rows)
        self._first_output = len(self.vars)
        for k, (name, unit, text) in enumerate(self._output_rows):
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated, description=f"{text} [{unit}]",
                getter=lambda k=k: self._y[k]))
        self._sim = None
        self._failed = False

    # -- variable registration ---------------------------------------------------------

    def _register_parameter(self, name, meta, value):
        self._values[name] = value
        self._meta[name] = meta
        kind = meta["kind"]
        text = meta["description"]
        if kind == "real":
            cls, text = Real, f"{text} [{meta['unit']}]"
        elif kind == "enum":
            cls = Integer
            text += ": " + ", ".join(f"{i} {c}" for i, c in enumerate(meta["choices"]))
        else:
            cls = Boolean
        self.register_variable(cls(
            name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            start=value, description=text,
            getter=lambda name=name: self._values[name],
            setter=lambda v, name=name: self._set_parameter(name, v)))

    def _register_table(self, prefix, capacity, columns):
        """Parameters ``<prefix>_points`` and ``<prefix>[k].<column>`` for a table."""
        rows = [[0.0] * len(columns) for _ in range(capacity)]
        self._tables[prefix] = rows
        self._table_points[prefix] = 0
        self.register_variable(Integer(
            f"{prefix}_points", causality=Fmi2Causality.parameter,
            variability=Fmi2Variability.fixed, start=0,
            description=f"number of rows of {prefix} in use (0..{capacity})",
            getter=lambda: self._table_points[prefix],
            setter=lambda v: self._set_table(prefix, None, None, int(v))))
        for k in range(capacity):
            for j, (field, unit, text) in enumerate(columns):
                self.register_variable(Real(
                    f"{prefix}[{k + 1}].{field}", causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed, start=0.0,
                    description=f"{prefix} row {k + 1}: {text} [{unit}]",
                    getter=lambda k=k, j=j: rows[k][j],
                    setter=lambda v, k=k, j=j, f=field: self._set_table(
                        prefix, k, j, float(v), f"{prefix}[{k + 1}].{f}")))

    def _set_table(self, prefix, row, column, value, name=None):
        if not self._guard_fixed(name or f"{prefix}_points"):
            return
        if row is None:
            self._table_points[prefix] = value
        else:
            self._tables[prefix][row][column] = value

    def _current_parameters(self):
        """The validated parameter object of the values set (raises ParameterError)."""
        pm = self._params_mod
        values = dict(self._values)
        for prefix, (capacity, _) in pm.TABLES.items():
            points = self._table_points[prefix]
            if not 0 <= points <= capacity:
                raise pm.ParameterError(f"{prefix}_points", points, f"an integer 0..{capacity}")
            values[prefix] = tuple(tuple(row) for row in self._tables[prefix][:points])
        return self._defaults.with_values(values)

    def _guard_fixed(self, name) -> bool:
        """Fixed parameters cannot change once the model is initialised (FMI 2.0).

        Refused with an error message; the value is ignored and the instance is put in
        its error state (every later doStep is refused), rather than raising: a Python
        exception inside pythonfmu's fmi2SetReal corrupts the host's memory.
        """
        if not self._initialised:
            return True
        self.log(f"{name} is a fixed parameter: it cannot be set after initialisation "
                 f"(set it before fmi2ExitInitializationMode); the value is ignored and "
                 f"the instance refuses further steps", Fmi2Status.error)
        self._failed = True
        return False

    def _set_parameter(self, name, value):
        if self._guard_fixed(name):
            self._values[name] = value

    def _set_wind(self, k, value):
        self._wind[k] = float(value)
        if self._sim is not None:
            self._sim.u[k] = self._wind[k]

    # -- FMI life cycle ----------------------------------------------------------------

    def exit_initialization_mode(self):
        pm = self._params_mod
        self._initialised = True
        try:
            params = self._current_parameters()
            wind = self._wind
            if not all(math.isfinite(w) for w in wind):
                raise pm.ParameterError("wind.n|e|d", wind, "finite numbers [m/s]")
            self._sim = self._sim_mod.Simulator(params, start_time=self._start_time, wind=wind)
        except (pm.ParameterError, self._sim_mod.DomainError) as exc:
            # Refused without raising: pythonfmu 0.7 turns an exception here into
            # fmi2Fatal, and freeing such an instance (as FMI requires) corrupts the
            # host's memory. The instance instead stays in its error state: every
            # doStep is refused (fmi2Discard) and the outputs stay finite.
            self._failed = True
            self.log(f"initialisation failed: {exc}; every step will be refused",
                     Fmi2Status.error)
            return
        self._publish()

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)

    _start_time = 0.0
    _initialised = False

    def do_step(self, current_time, step_size):
        sim = self._sim
        if sim is None or self._failed:
            self.log("doStep refused: the instance has no successful initialisation, or a "
                     "fixed parameter was set after it", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: communicationStepSize = {step_size!r}: accepted > 0 [s]",
                     Fmi2Status.error)
            return False
        substeps = step_size / sim.params.solver.max_step
        if substeps > MAX_SUBSTEPS:
            self.log(f"doStep: communicationStepSize = {step_size!r} s needs {substeps:.3g} "
                     f"integrator steps of solver.max_step = {sim.params.solver.max_step:g} s; "
                     f"accepted at most {MAX_SUBSTEPS:g} per communication step",
                     Fmi2Status.error)
            return False
        if not all(math.isfinite(v) for v in sim.u):
            self.log(f"doStep: wind input {list(sim.u)} is not finite", Fmi2Status.error)
            return False
        sim.time = float(current_time)
        try:
            sim.step(step_size)
        except self._sim_mod.DomainError as exc:
            self.log(str(exc), Fmi2Status.discard)
            return False
        self._publish()
        return True

    # -- FMU state: the whole internal state, not only the registered variables -----

    def _get_fmu_state(self):
        sim = self._sim
        return {
            "values": dict(self._values), "wind": list(self._wind),
            "tables": {k: [list(r) for r in rows] for k, rows in self._tables.items()},
            "points": dict(self._table_points), "start_time": self._start_time,
            "failed": self._failed,
            "sim": None if sim is None else {
                "x": sim.x.tolist(), "time": sim.time, "u": sim.u.tolist()},
        }

    def _set_fmu_state(self, state):
        self._values = dict(state["values"])
        self._wind = list(state["wind"])
        for prefix, rows in state["tables"].items():
            self._tables[prefix][:] = [list(r) for r in rows]
        self._table_points = dict(state["points"])
        self._start_time = state["start_time"]
        self._failed = state["failed"]
        saved = state["sim"]
        if saved is None:
            self._sim = None
            return
        params = self._current_parameters()
        if self._sim is None or self._sim.params != params:
            # another instance's state: rebuild the simulator for its parameters
            self._sim = self._sim_mod.Simulator(params, start_time=saved["time"],
                                                wind=saved["u"])
        sim = self._sim
        sim.x[:] = saved["x"]
        sim.time = saved["time"]
        sim.u[:] = saved["u"]
        sim.update_outputs()
        self._publish()

    def _publish(self):
        self._y = self._sim.y.tolist()

    def get_real(self, vrs):
        # The outputs are read every step: index the published list directly.
        first, y, variables = self._first_output, self._y, self.vars
        return [y[vr - first] if vr >= first else float(variables[vr].getter()) for vr in vrs]
