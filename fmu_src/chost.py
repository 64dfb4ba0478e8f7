"""Build and run ``fmi2_host``, the project's own FMI 2.0 co-simulation host in C.

The host (``c/fmi2_host.c`` beside this module, with the standard's declarations in
``c/fmi2.h``) proves that an FMU runs outside Python: it ``dlopen``\\ s the FMU's
library, steps it on a fixed grid and writes real outputs to a CSV file. It parses no
XML; :func:`run_host` reads the model description with fmpy and passes value references
on the command line.

:func:`build_host` compiles it once per source version with the system C compiler into
a cache folder; :func:`run_host` extracts an FMU, runs the host on it and reads the
result back, in an environment without Python variables (:func:`clean_env`): the FMU's
binary loads the libpython it was built with by itself.

Examples
--------
>>> from parafmu.fmu_src.chost import run_host
>>> run = run_host("dist/WindGust.fmu", stop=1.0, step=0.1,
...                start_values={"base_n": 2.0})                 # doctest: +SKIP
>>> run.returncode, run.result["wind.n"][-1]                     # doctest: +SKIP
(0, 2.0)
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .packaging import c_compiler

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "c" / "fmi2_host.c"
HEADER = HERE / "c" / "fmi2.h"
#: compiler flags (the compiler itself is ``$CC``, else ``cc``, else ``gcc``)
CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra")
LIBS = ("-ldl",)

#: exit statuses of the host
EXIT_OK, EXIT_DISCARD, EXIT_ERROR, EXIT_LOAD, EXIT_USAGE = 0, 1, 2, 3, 4

_SUMMARY = re.compile(r"^steps=(\d+) wall_s=(\S+) realtime_factor=(\S+)\s*$", re.M)


@dataclass
class HostRun:
    """The outcome of one :func:`run_host` call.

    Attributes
    ----------
    returncode : int
        Exit status of the host: 0 OK (fmi2Warning included), 1 a call returned
        fmi2Discard, 2 fmi2Error or fmi2Fatal, 3 loading failed or fmi2Instantiate
        returned NULL, 4 bad command line or unwritable CSV; negative: killed by that
        signal (``-11``: a segmentation fault).
    stdout, stderr : str
        What the host printed; the FMU's log messages are in `stderr`.
    result : numpy.ndarray or None
        Structured array with the field ``time`` and one field per output name, one
        row at the start time and one after every step; None when no CSV was written.
    realtime_factor : float or None
        Simulated time over the wall time of the FMU's calls in the stepping loops
        (fmi2DoStep and fmi2GetReal, not the CSV writing), from the host's last line
        (None when it did not print it).
    steps : int or None
        Number of successful ``fmi2DoStep`` calls, over all repeats.
    wall_s : float or None
        Wall time of the FMU's calls in the stepping loops [s], over all repeats.
    command : list of str
        The command line that was run.
    """

    returncode: int
    stdout: str
    stderr: str
    result: np.ndarray | None
    realtime_factor: float | None = None
    steps: int | None = None
    wall_s: float | None = None
    command: list = field(default_factory=list)


def _writable_dir(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe-"):
            pass
        return True
    except OSError:
        return False


def default_cache_dir() -> Path:
    """The folder the host is built into.

    Returns
    -------
    pathlib.Path
        ``$PARAFMU_CACHE_DIR``, else ``$XDG_CACHE_HOME/parafmu``, else
        ``~/.cache/parafmu``; when that folder cannot be written, a per-user folder in
        the temporary directory.
    """
    if os.environ.get("PARAFMU_CACHE_DIR"):
        preferred = Path(os.environ["PARAFMU_CACHE_DIR"])
    elif os.environ.get("XDG_CACHE_HOME"):
        preferred = Path(os.environ["XDG_CACHE_HOME"]) / "parafmu"
    else:
        preferred = Path.home() / ".cache" / "parafmu"
    if _writable_dir(preferred):
        return preferred
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"parafmu-{uid}"


def build_host(cache_dir: str | os.PathLike | None = None) -> Path:
    """Compile ``fmi2_host`` (once per source version) and return the executable.

    The command is ``cc -O2 -std=c99 -Wall -Wextra -o <exe> fmi2_host.c -ldl``. The
    executable is named by the SHA-256 of the host's source and header (and the
    flags), so a changed source is built again and an unchanged one never; it is
    compiled to a temporary file and moved into place, so concurrent builds are safe.

    Parameters
    ----------
    cache_dir : path-like, optional
        Folder of the executable; default :func:`default_cache_dir`.

    Returns
    -------
    pathlib.Path
        The executable.

    Raises
    ------
    RuntimeError
        When no C compiler is found or compiling fails (the message names the
        compiler command and contains its output).
    """
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    digest = hashlib.sha256()
    for part in (SOURCE.read_bytes(), HEADER.read_bytes(), " ".join(CFLAGS + LIBS).encode()):
        digest.update(part)
        digest.update(b"\0")
    exe = folder / f"fmi2_host-{digest.hexdigest()[:20]}"
    if exe.is_file() and os.access(exe, os.X_OK):
        return exe
    folder.mkdir(parents=True, exist_ok=True)
    compiler = c_compiler()
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".fmi2_host-", suffix=".partial")
    os.close(fd)
    command = [*compiler, *CFLAGS, "-o", tmp, str(SOURCE), *LIBS]
    try:
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=300,
                                  cwd=SOURCE.parent)
        except OSError as exc:
            raise RuntimeError(f"cannot run the C compiler {compiler[0]}: {exc}") from exc
        if done.returncode != 0:
            raise RuntimeError(
                f"compiling fmi2_host failed (exit status {done.returncode}) with "
                f"{compiler[0]}:\n$ {shlex.join(command)}\n{done.stdout}{done.stderr}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, exe)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return exe


#: variables that change how a Python runs: stripped from the host's environment, since
#: the FMU's binary finds its Python itself (see :func:`clean_env`)
PYTHON_VARIABLES = ("LD_PRELOAD", "PYTHONPATH", "PYTHONMALLOC", "PYTHONHOME")


def clean_env(base: dict | None = None, **extra: str) -> dict:
    """The environment of a C host: `base` without the Python variables.

    parafmu's FMI binary needs nothing from the environment in a C host: it loads the
    libpython recorded when the FMU was built, sets that Python's home and adds its
    site folders. So the host runs without ``LD_PRELOAD``, ``PYTHONPATH``,
    ``PYTHONMALLOC`` and ``PYTHONHOME`` (:data:`PYTHON_VARIABLES`), whatever this
    process was started with.

    Parameters
    ----------
    base : dict, optional
        Environment to start from (copied); default this process's.
    **extra : str
        Variables to set afterwards (e.g. ``PYTHONMALLOC="debug"`` on purpose).

    Returns
    -------
    dict
        The environment.
    """
    env = {k: v for k, v in (os.environ if base is None else base).items()
           if k not in PYTHON_VARIABLES}
    env.update(extra)
    return env


def _set_argument(variable, value) -> str:
    kind = variable.type
    if kind == "Real":
        text = repr(float(value))
        code = "r"
    elif kind in ("Integer", "Enumeration"):
        if isinstance(value, bool) or int(value) != value:
            raise ValueError(f"{variable.name}: {value!r} is not an integer")
        text = str(int(value))
        code = "i"
    elif kind == "Boolean":
        text = "1" if bool(value) else "0"
        code = "b"
    else:
        raise ValueError(f"{variable.name}: fmi2_host sets Real, Integer, Enumeration "
                         f"and Boolean variables, not {kind}")
    return f"{variable.name}={variable.valueReference}:{code}:{text}"


def read_csv(path: str | os.PathLike, names: list[str]) -> np.ndarray | None:
    """Read a CSV written by the host into a structured array.

    Parameters
    ----------
    path : path-like
        The CSV file (header ``time,<vr>,...``).
    names : list of str
        Field names of the output columns, in the order of the header.

    Returns
    -------
    numpy.ndarray or None
        Fields ``time`` and `names` (float64); None when the file is missing or empty.
    """
    path = Path(path)
    if not path.is_file():
        return None
    lines = path.read_text().splitlines()
    if not lines:
        return None
    header = lines[0].split(",")
    if len(header) != len(names) + 1:
        raise ValueError(f"{path}: header {lines[0]!r} does not have {len(names)} outputs")
    dtype = np.dtype([("time", np.float64)] + [(name, np.float64) for name in names])
    rows = [tuple(float(x) for x in line.split(",")) for line in lines[1:] if line]
    return np.array(rows, dtype=dtype)


def run_host(fmu_path, *, stop: float, step: float, start: float = 0.0,
             start_values: dict | None = None, outputs: list[str] | None = None,
             csv: str | os.PathLike | None = None, log: bool = False, repeat: int = 1,
             env: dict | None = None, timeout: float = 600,
             extra_args: list[str] = (), host: str | os.PathLike | None = None) -> HostRun:
    """Run an FMU in ``fmi2_host``.

    Parameters
    ----------
    fmu_path : path-like
        The ``.fmu`` archive (extracted into a temporary folder with ``fmpy.extract``)
        or an already extracted FMU folder (used as it is).
    stop, step : float
        Stop time and communication step [s]; the host does
        ``round((stop - start) / step)`` steps of exactly `step`.
    start : float, optional
        Start time [s].
    start_values : dict, optional
        Variable name -> value, set in initialization mode (Real, Integer,
        Enumeration or Boolean variables).
    outputs : list of str, optional
        Names of Real variables to record; default all Real outputs.
    csv : path-like, optional
        Where the host writes its CSV; default a temporary file. The result is read
        from it either way.
    log : bool, optional
        ``loggingOn`` of ``fmi2Instantiate`` (``--log``).
    repeat : int, optional
        Number of instantiate ... free cycles in the one process (``--repeat``); the
        CSV holds the last.
    env : dict, optional
        The complete environment of the host; default :func:`clean_env` (this
        process's without ``LD_PRELOAD``, ``PYTHONPATH``, ``PYTHONMALLOC``,
        ``PYTHONHOME``).
    timeout : float, optional
        Seconds before the host is killed (``subprocess.TimeoutExpired``).
    extra_args : list of str, optional
        More host arguments (``--dlclose``, ``--quiet``).
    host : path-like, optional
        The executable; default :func:`build_host`.

    Returns
    -------
    HostRun
        Exit status, output, the recorded result and the real-time factor.

    Raises
    ------
    ValueError
        For an unknown variable name, an output that is not Real, or a start value
        of the wrong kind.
    """
    import fmpy

    exe = Path(host) if host is not None else build_host()
    start_values = dict(start_values or {})
    with tempfile.TemporaryDirectory(prefix="parafmu-chost-") as tmp:
        fmu_path = Path(fmu_path)
        if fmu_path.is_dir():
            unzipped = fmu_path
        else:
            unzipped = Path(fmpy.extract(str(fmu_path), unzipdir=os.path.join(tmp, "fmu")))
        md = fmpy.read_model_description(str(unzipped))
        if md.coSimulation is None:
            raise ValueError(f"{fmu_path}: not a co-simulation FMU")
        by_name = {v.name: v for v in md.modelVariables}
        if outputs is None:
            outputs = [v.name for v in md.modelVariables
                       if v.causality == "output" and v.type == "Real"]
        for name in list(start_values) + list(outputs):
            if name not in by_name:
                raise ValueError(f"{fmu_path}: no variable {name!r}")
        for name in outputs:
            if by_name[name].type != "Real":
                raise ValueError(f"{name}: fmi2_host records Real variables, not "
                                 f"{by_name[name].type}")
        csv_path = Path(csv) if csv is not None else Path(tmp) / "result.csv"
        if csv is not None and csv_path.exists():
            csv_path.unlink()
        command = [str(exe), str(unzipped),
                   "--model-identifier", md.coSimulation.modelIdentifier,
                   "--guid", md.guid,
                   "--start", repr(float(start)), "--stop", repr(float(stop)),
                   "--step", repr(float(step)), "--csv", str(csv_path),
                   "--repeat", str(int(repeat))]
        for name, value in start_values.items():
            command += ["--set", _set_argument(by_name[name], value)]
        for name in outputs:
            command += ["--output", str(by_name[name].valueReference)]
        if log:
            command.append("--log")
        command += list(extra_args)
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout,
                              env=clean_env() if env is None else env)
        result = read_csv(csv_path, list(outputs))
    run = HostRun(done.returncode, done.stdout, done.stderr, result, command=command)
    match = None
    for match in _SUMMARY.finditer(done.stdout):
        pass
    if match is not None:
        run.steps = int(match.group(1))
        run.wall_s = float(match.group(2))
        run.realtime_factor = float(match.group(3))
    return run
