"""The kernels' disk cache (``model/jit.py``) and the FMU core's copy
(``fmu_src/core_cache.py``) with read-only homes and cache folders, stale caches and
processes starting at once.

Each case runs real child processes that load the package the way the FMU does: load
``core_cache.py`` by its path, ``stable_copy`` the package, import the copy by path under
its content-derived name. What a child compiled or loaded is read from the numba
dispatchers' ``stats`` (cache hits and misses), not from timings.

Read-only must really be read-only: folders are made read-only with ``chmod``, which
stops root (CI) only without its capabilities to bypass permissions, so as root the
children run under ``setpriv --bounding-set=-dac_override,-dac_read_search`` (still
uid 0, so the interpreter under a private ``/root`` stays reachable, which a switch to
``nobody`` would not give). The fixture ``child`` checks that a child really cannot
write a read-only folder, and fails (not skips) otherwise.

Most cases use a small package (``jit.py`` and two kernel modules: a kernel inlining a
kernel of another file, the case numba's own stale check misses, and a module that is
not a kernel source); the cases of the whole model import it (all its kernels
decorated) and compile its atmosphere only (``PARAFMU_LAZY_JIT``: not the whole core).

The cache is one per version of the kernel sources, shared by every copy of the
package whatever its import name (the installed package and the FMU's copy): a child
importing another copy of the same kernels compiles nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from parafmu.fmu_src.build import HOST_ONLY  # the model modules the FMU does not carry

pytestmark = pytest.mark.slow  # child processes compiling kernels

ROOT = Path(__file__).resolve().parents[1]
JIT = ROOT / "model" / "jit.py"
CORE_CACHE = ROOT / "fmu_src" / "core_cache.py"
AS_ROOT = os.geteuid() == 0
SETPRIV = shutil.which("setpriv")
#: As root: the child keeps uid 0 without the capabilities that ignore permission bits.
NO_OVERRIDE = "--bounding-set=-dac_override,-dac_read_search"
#: The small package's kernel sources: jit.py and the two modules importing it
#: (notes.py imports helpers.py, not jit.py, and no kernel source imports it).
MINI_KERNEL_SOURCES = ("helpers.py", "jit.py", "kernels.py")

HELPERS = '''\
from .jit import inline

SCALE = {scale}


@inline
def weight(x):
    return SCALE * x + 1.0
'''

NOTES = '''\
"""Not a kernel source: uses a kernel module, as cases.py uses parameters.py."""
from .helpers import SCALE

TEXT = "weights scaled by %g" % SCALE
'''

KERNELS = '''\
from .helpers import weight
from .jit import kernel


@kernel
def total(xs):
    s = 0.0
    for x in xs:
        s += weight(x)
    return s


@kernel
def shares(xs, out):
    t = total(xs)
    for i in range(xs.size):
        out[i] = weight(xs[i]) / t
'''

CHILD = r'''
import importlib, importlib.util, json, os, pathlib, sys, time
config = json.loads(sys.argv[1])
source = config["source"]
# numpy and numba imported before the start (they take a second of a shared core): the
# processes started together then race from the start on what the cache does
import numpy, numba
if config["barrier"]:  # processes started together: each says it is ready, all go at once
    barrier = pathlib.Path(config["barrier"])
    (barrier / f"ready-{os.getpid()}").touch()
    watchdog = time.monotonic() + 120
    while len(list(barrier.glob("ready-*"))) < config["together"]:
        if time.monotonic() > watchdog:
            sys.exit("the other processes were not ready after 120 s")
        time.sleep(0.001)
if config["fmu"]:  # as the FMU: core_cache.py by its path, the copy by its path
    spec = importlib.util.spec_from_file_location("_test_core_cache", config["core_cache"])
    core_cache = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(core_cache)
    folder = str(core_cache.stable_copy(source, config["digest"]))
else:
    folder = source
name = config["name"]
spec = importlib.util.spec_from_file_location(
    name, folder + "/__init__.py", submodule_search_locations=[folder])
package = importlib.util.module_from_spec(spec)
sys.modules[name] = package
spec.loader.exec_module(package)
import numpy as np
if config["full"]:  # every module (every kernel decorated), two kernels compiled
    import pathlib
    for path in sorted(pathlib.Path(folder).glob("*.py")):
        importlib.import_module(name + "." + path.stem)
    atmosphere = sys.modules[name + ".atmosphere"]
    result = []
    for h in (0.0, 1500.0, 30000.0):
        result += [float(v) for v in atmosphere.us1976(h)]
        us1976_code = int(sys.modules[name + ".choices"].AtmosphereModel.US1976)  # an int: the enum class differs per copy
        result.append(float(atmosphere.density(us1976_code, h, 0.0, 0.0, 0.0)))
else:
    kernels = importlib.import_module(name + ".kernels")
    result = []
    for kind in config["kinds"]:
        xs = np.arange(6, dtype=kind)
        out = np.empty(6)
        kernels.shares(xs, out)
        result += [kernels.total(xs)] + out.tolist()
hits = misses = 0
paths = set()
seen = set()
for modname, module in list(sys.modules.items()):
    if not modname.startswith(name + "."):
        continue
    for obj in vars(module).values():
        if id(obj) in seen or not (hasattr(obj, "stats") and hasattr(obj, "py_func")):
            continue
        seen.add(id(obj))
        stats = obj.stats
        hits += sum(stats.cache_hits.values())
        misses += sum(stats.cache_misses.values())
        if stats.cache_hits or stats.cache_misses:
            paths.add(stats.cache_path)
print(json.dumps(dict(folder=folder, result=result, hits=hits, misses=misses,
                      paths=sorted(paths))))
'''


def digest_of(folder: Path, names) -> str:
    """sha256 over the names and contents of the files ``names`` of ``folder``."""
    digest = hashlib.sha256()
    for name in sorted(names):
        digest.update(name.encode() + b"\0" + (folder / name).read_bytes())
    return digest.hexdigest()


def core_digest(folder: Path) -> str:
    """The FMU build's ``core_sha256`` of a package folder: all its ``*.py``."""
    return digest_of(folder, [p.name for p in folder.glob("*.py")])


def kernels_folder(root: Path, folder: Path, names=MINI_KERNEL_SOURCES) -> Path:
    """Where jit.py keeps the kernels of the package ``folder`` under ``root``."""
    return root / f"kernels-{digest_of(folder, names)[:16]}"


def _walk(path: Path):
    yield path
    if path.is_dir() and not path.is_symlink():
        yield from path.rglob("*")


class Child:
    """Runs child processes that read-only folders really stop (see the module's text)."""

    def __init__(self, base: Path):
        self.base = base
        self.script = base / "child.py"
        self.script.write_text(CHILD)
        self.uid = os.getuid()

    @staticmethod
    def writable(path: Path) -> Path:
        """Make ``path`` (created if missing) and all below it writable by the child."""
        path.mkdir(parents=True, exist_ok=True)
        for p in _walk(path):
            if not p.is_symlink():
                p.chmod(p.stat().st_mode | stat.S_IWUSR | stat.S_IRUSR
                        | (stat.S_IXUSR if p.is_dir() else 0))
        return path

    @staticmethod
    def readonly(path: Path) -> Path:
        """Make ``path`` (created if missing) and all below it readable, not writable."""
        path.mkdir(parents=True, exist_ok=True)
        for p in _walk(path):
            if p.is_symlink():
                continue
            mode = p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH)
            p.chmod(mode | stat.S_IRUSR | (stat.S_IXUSR if p.is_dir() else 0))
        return path

    @staticmethod
    def command(*args: str) -> list[str]:
        return [SETPRIV, NO_OVERRIDE, *args] if AS_ROOT else list(args)

    def env(self, home: Path, tmp: Path, cache_dir: Path | None = None) -> dict:
        env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(home),
               "TMPDIR": str(tmp), "LANG": "C.UTF-8", "PARAFMU_LAZY_JIT": "1"}
        if cache_dir is not None:
            env["PARAFMU_CACHE_DIR"] = str(cache_dir)
        return env

    def start(self, env: dict, source: Path, *, fmu: bool = True, full: bool = False,
              kinds=("float64",), barrier: Path | None = None, together: int = 1,
              name: str | None = None) -> subprocess.Popen:
        """A child; with ``barrier`` (a writable folder) it waits there, after importing
        numpy and numba, until ``together`` children are ready, and all go at once."""
        config = dict(source=str(source), fmu=fmu, full=full, kinds=list(kinds),
                      barrier=str(barrier) if barrier else "", together=together,
                      core_cache=str(CORE_CACHE), digest=core_digest(source),
                      name=name or f"_parafmu_core_{core_digest(source)[:16]}")
        return subprocess.Popen(self.command(sys.executable, str(self.script),
                                             json.dumps(config)),
                                env=env, cwd=str(self.base), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)

    @staticmethod
    def finish(proc: subprocess.Popen, timeout: float = 240) -> dict:
        out, err = proc.communicate(timeout=timeout)
        assert proc.returncode == 0, f"child failed ({proc.returncode}):\n{err}"
        report = json.loads(out.strip().splitlines()[-1])
        report["stderr"] = err
        return report

    def run(self, env: dict, source: Path, **options) -> dict:
        return self.finish(self.start(env, source, **options))


@pytest.fixture
def base():
    """The test's folder (its read-only folders made writable again at the end)."""
    folder = Path(tempfile.mkdtemp(prefix="parafmu-kernel-cache-"))
    yield folder
    for p in _walk(folder):  # read-only folders must be writable to delete their files
        if p.is_dir() and not p.is_symlink():
            p.chmod(p.stat().st_mode | stat.S_IRWXU)
    shutil.rmtree(folder)


@pytest.fixture
def child(base) -> Child:
    """The child runner, after checking that read-only folders stop its writes."""
    if AS_ROOT:
        assert SETPRIV, ("the tests run as root, where permission bits do not stop writes; "
                         "they need setpriv (util-linux) to run children without "
                         "CAP_DAC_OVERRIDE")
    runner = Child(base)
    ro = runner.readonly(base / "probe-ro")
    rw = runner.writable(base / "probe-rw")
    probe = ("import sys\nfor folder, expected in ((sys.argv[1], False), (sys.argv[2], True)):\n"
             "    try:\n        open(folder + '/x', 'w').close(); ok = True\n"
             "    except OSError:\n        ok = False\n"
             "    assert ok == expected, (folder, ok)\n")
    check = subprocess.run(runner.command(sys.executable, "-c", probe, str(ro), str(rw)),
                           capture_output=True, text=True, cwd=str(base))
    assert check.returncode == 0, (
        f"cannot run a child that a read-only folder stops (as root: setpriv {NO_OVERRIDE}, "
        f"which needs CAP_SETPCAP):\n{check.stderr}")
    return runner


def mini_package(folder: Path, scale: float = 3.0) -> Path:
    """The small package: this repository's jit.py and two kernel modules."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy2(JIT, folder / "jit.py")
    (folder / "__init__.py").write_text('"""A small copy of the model package\'s jit."""\n')
    (folder / "helpers.py").write_text(HELPERS.format(scale=scale))
    (folder / "kernels.py").write_text(KERNELS)
    (folder / "notes.py").write_text(NOTES)
    return folder


def edit_source(path: Path, text: str) -> None:
    """Rewrite a source as an editor would, a later modification time included:
    Python's bytecode cache trusts the size and the mtime in whole seconds, and the
    edit keeps the size (scale 3.0 -> 5.0), so an edit within the same second would run
    the old bytecode whatever the kernel cache does."""
    before = path.stat().st_mtime
    path.write_text(text)
    os.utime(path, (before + 2.0, before + 2.0))


def expected(scale: float = 3.0) -> list[float]:
    """What the child computes for one kind of array: total, then the six shares."""
    weights = [scale * x + 1.0 for x in range(6)]
    return [sum(weights)] + [w / sum(weights) for w in weights]


def resources(child: Child, full: bool = False) -> Path:
    """The FMU's resources/parafmu_core, read-only for the child (as build.py makes it)."""
    core = child.base / "resources" / "parafmu_core"
    if full:
        core.mkdir(parents=True)
        for path in sorted((ROOT / "model").glob("*.py")):
            if path.name not in HOST_ONLY:
                shutil.copy2(path, core / path.name)
    else:
        mini_package(core)
    child.readonly(core.parent)
    return core


def under(path: str, folder: Path) -> bool:
    return Path(path).resolve().is_relative_to(folder.resolve())


def fallback_root(tmp: Path, child: Child) -> Path:
    return tmp / f"parafmu-{child.uid}"


@pytest.mark.parametrize("where", ["home", "PARAFMU_CACHE_DIR"])
def test_read_only_root_with_cache_loads_without_compiling(child, where):
    source = resources(child)
    tmp = child.writable(child.base / "tmp")
    home = child.writable(child.base / "home")
    cache_dir = home / "shared-cache" if where == "PARAFMU_CACHE_DIR" else None
    env = child.env(home, tmp, cache_dir)
    root = cache_dir if cache_dir else home / ".cache" / "parafmu"
    first = child.run(env, source)
    assert first["misses"] > 0 and first["hits"] == 0
    assert under(first["folder"], root) and first["result"] == pytest.approx(expected())
    child.readonly(home)
    second = child.run(env, source)
    assert second["folder"] == first["folder"]
    assert second["misses"] == 0 and second["hits"] > 0, second
    assert all(under(p, root) for p in second["paths"]), second["paths"]
    assert second["result"] == first["result"]
    assert not (fallback_root(tmp, child) / f"fmu-core-{core_digest(source)[:16]}").exists()
    assert second["stderr"] == "", "a warm cache is silent"
    assert "parafmu: compiling" in first["stderr"] and "... done in" in first["stderr"]
    # a signature the read-only cache lacks: compiled and saved in the temp folder,
    # then loaded from there (the others still from the read-only cache)
    more = child.run(env, source, kinds=("float64", "int64"))
    assert more["hits"] > 0 and more["misses"] > 0
    last = child.run(env, source, kinds=("float64", "int64"))
    assert last["misses"] == 0 and last["result"] == more["result"]
    assert all(under(p, fallback_root(tmp, child)) for p in last["paths"]), last["paths"]
    assert list(kernels_folder(fallback_root(tmp, child), source).glob("*.nbi"))


@pytest.mark.parametrize("where", ["home", "PARAFMU_CACHE_DIR"])
def test_read_only_empty_root_compiles_once(child, where):
    """Nothing in the read-only root: the copy and its kernels go to <tmp>/parafmu-<uid>."""
    source = resources(child)
    tmp = child.writable(child.base / "tmp")
    home = child.readonly(child.base / "home")
    cache_dir = child.readonly(child.base / "shared-cache") if where != "home" else None
    env = child.env(home, tmp, cache_dir)
    first = child.run(env, source)
    assert first["misses"] > 0 and first["result"] == pytest.approx(expected())
    assert under(first["folder"], fallback_root(tmp, child)), first["folder"]
    second = child.run(env, source)
    assert second["folder"] == first["folder"]
    assert second["misses"] == 0 and second["hits"] > 0, second
    assert second["result"] == first["result"]
    assert stat.S_IMODE(fallback_root(tmp, child).stat().st_mode) == 0o700


def cache_files(folder: Path) -> set:
    """The names of the cache files (index and data) in ``folder``."""
    return {p.name for p in folder.glob("*.nb[ic]")}


def test_edited_kernel_source_is_compiled_again(child):
    """An edited helper inlined into the kernels of another file (kernels.py unchanged):
    the kernels are compiled again, in the folder of the new sources; the next run
    loads them."""
    package = child.writable(mini_package(child.base / "pkg"))
    home = child.writable(child.base / "home")
    env = child.env(home, child.writable(child.base / "tmp"))
    root = home / ".cache" / "parafmu"
    old = child.run(env, package, fmu=False)
    assert old["misses"] > 0 and old["result"] == pytest.approx(expected(3.0))
    assert all(under(p, kernels_folder(root, package)) for p in old["paths"]), old["paths"]
    old_folder = kernels_folder(root, package)
    edit_source(package / "helpers.py", HELPERS.format(scale=5.0))
    new = child.run(env, package, fmu=False)
    assert new["result"] == pytest.approx(expected(5.0)), "the stale cache was used"
    assert new["misses"] > 0 and new["hits"] == 0
    assert kernels_folder(root, package) != old_folder
    assert all(under(p, kernels_folder(root, package)) for p in new["paths"]), new["paths"]
    again = child.run(env, package, fmu=False)
    assert again["misses"] == 0 and again["hits"] > 0, again
    assert again["result"] == new["result"]


def test_edited_module_outside_the_kernels_keeps_them(child):
    """notes.py imports a kernel module but is none (as cases.py): editing it compiles
    nothing."""
    from parafmu.model.jit import kernel_sources

    package = child.writable(mini_package(child.base / "pkg"))
    assert kernel_sources(package) == [package / name for name in MINI_KERNEL_SOURCES]
    env = child.env(child.writable(child.base / "home"), child.writable(child.base / "tmp"))
    first = child.run(env, package, fmu=False)
    assert first["misses"] > 0
    edit_source(package / "notes.py", NOTES.replace("scaled by", "multiplied by"))
    second = child.run(env, package, fmu=False)
    assert second["misses"] == 0 and second["hits"] > 0, second
    assert second["paths"] == first["paths"] and second["result"] == first["result"]


def test_kernel_sources_of_the_model():
    """The model's kernel sources: every module defining a kernel, and parameters.py
    (the kernels read its index constants); not the loaders and drivers around them."""
    import re

    from parafmu.model import jit

    names = {path.name for path in jit.kernel_sources()}
    defining = {path.name for path in (ROOT / "model").glob("*.py")
                if re.search(r"^@(kernel|inline)$|c_function\(", path.read_text(), re.M)}
    assert {"dynamics.py", "integrator.py", "cstep.py", "atmosphere.py"} <= defining
    assert defining <= names and {"jit.py", "parameters.py", "workspace.py"} <= names
    assert not names & {"cases.py", "units.py", "simulation.py", "initial.py", "__init__.py"}
    assert jit.KERNEL_DIGEST == digest_of(ROOT / "model", names)


def test_old_kernel_folders_are_pruned(child):
    """A cache root keeps the kernels of the last KEEP_FOLDERS versions of the sources."""
    from parafmu.model.jit import KEEP_FOLDERS

    package = child.writable(mini_package(child.base / "pkg"))
    home = child.writable(child.base / "home")
    root = home / ".cache" / "parafmu"
    old = [root / f"kernels-{k:016d}" for k in range(KEEP_FOLDERS + 1)]
    for k, folder in enumerate(old):   # written 10, 9, ... hours ago
        folder.mkdir(parents=True)
        (folder / "x.nbi").write_bytes(b"")
        os.utime(folder, (time.time() - 36000 + 3600 * k,) * 2)
    child.run(child.env(home, child.writable(child.base / "tmp")), package, fmu=False)
    kept = sorted(p.name for p in root.glob("kernels-*"))
    assert kept == sorted([kernels_folder(root, package).name]
                          + [f.name for f in old[-(KEEP_FOLDERS - 1):]])


def test_another_copy_under_another_name_compiles_nothing(child):
    """What the package compiled, the FMU's copy (another folder, another import name)
    loads, and the other way round: no kernel compiled, no cache file added."""
    package = child.writable(mini_package(child.base / "pkg"))
    source = resources(child)
    home = child.writable(child.base / "home")
    env = child.env(home, child.writable(child.base / "tmp"))
    folder = kernels_folder(home / ".cache" / "parafmu", package)
    first = child.run(env, package, fmu=False, name="installed_package")
    assert first["misses"] > 0 and first["result"] == pytest.approx(expected())
    files = cache_files(folder)
    assert files
    fmu = child.run(env, source)   # as the FMU: its stable copy, _parafmu_core_<hash>
    assert not under(fmu["folder"], package) and "_parafmu_core_" not in "installed_package"
    assert fmu["misses"] == 0 and fmu["hits"] == first["misses"], fmu
    assert fmu["result"] == first["result"] and cache_files(folder) == files
    assert fmu["stderr"] == "", "nothing compiled: nothing said"
    # a signature only the FMU compiled: loaded by the package
    more = child.run(env, source, kinds=("int64",))
    assert more["misses"] > 0
    back = child.run(env, package, fmu=False, name="installed_package", kinds=("int64",))
    assert back["misses"] == 0 and back["result"] == more["result"]


def full_model(folder: Path) -> Path:
    """A copy of the whole model package (cases.py and units.py included)."""
    folder.mkdir(parents=True)
    for path in sorted((ROOT / "model").glob("*.py")):
        shutil.copy2(path, folder / path.name)
    return folder


def test_model_kernels_shared_by_the_package_and_the_fmu_copy(child):
    """The whole model: the package (cases.py, units.py included) compiles, the FMU's
    core (without them) loads; then editing cases.py compiles nothing either."""
    from parafmu.model.jit import kernel_sources

    package = child.writable(full_model(child.base / "pkg"))
    names = [path.name for path in kernel_sources(package)]
    source = resources(child, full=True)
    home = child.writable(child.base / "home")
    env = child.env(home, child.writable(child.base / "tmp"))
    folder = kernels_folder(home / ".cache" / "parafmu", package, names)
    first = child.run(env, package, fmu=False, full=True, name="installed_model")
    assert first["misses"] > 0 and first["result"][3] == pytest.approx(1.225, rel=1e-3)
    files = cache_files(folder)
    fmu = child.run(env, source, full=True)
    assert fmu["misses"] == 0 and fmu["hits"] > 0, fmu
    assert fmu["result"] == first["result"] and cache_files(folder) == files
    with open(package / "cases.py", "a") as cases:
        cases.write("\n# an edit of the case loader\n")
    edited = child.run(env, package, fmu=False, full=True, name="installed_model")
    assert edited["misses"] == 0 and edited["hits"] > 0, edited
    assert cache_files(folder) == files


@pytest.mark.parametrize("temp", ["read-only", "writable by others"])
def test_nothing_writable_compiles_without_cache(child, temp):
    """Read-only home and no usable <tmp>/parafmu-<uid> (read-only, or writable by
    others: then never used, since code and pickles are loaded from it): runs every
    time, compiling, and never fails."""
    source = resources(child)
    tmp = child.writable(child.base / "tmp")
    unusable = fallback_root(tmp, child)
    if temp == "read-only":
        child.readonly(unusable)
    else:
        unusable.mkdir()
        unusable.chmod(0o777)
    env = child.env(child.readonly(child.base / "home"), tmp)
    for _ in range(2):
        report = child.run(env, source)
        assert report["folder"] == str(source)
        assert report["misses"] > 0 and report["hits"] == 0
        assert report["result"] == pytest.approx(expected())
    assert list(unusable.iterdir()) == []


def test_processes_starting_at_once(child):
    """Empty writable cache: four processes copy the package and call its kernels at
    once (two with each of two signatures): all succeed with the same results, and each
    signature is compiled by one of them only, the other waiting on the compile lock and
    loading what it saved; the cache they left serves both signatures."""
    source = resources(child)
    env = child.env(child.writable(child.base / "home"), child.writable(child.base / "tmp"))
    kinds = [("float64",), ("int64",), ("float64",), ("int64",)]
    barrier = child.writable(child.base / "barrier")
    procs = [child.start(env, source, kinds=k, barrier=barrier, together=len(kinds))
             for k in kinds]
    reports = [child.finish(p) for p in procs]
    assert len(list(barrier.glob("ready-*"))) == len(kinds)   # all met at the barrier
    assert len({r["folder"] for r in reports}) == 1
    for report in reports:
        assert report["result"] == pytest.approx(expected())
    assert reports[0]["result"] == reports[2]["result"]
    assert reports[1]["result"] == reports[3]["result"]
    for pair in ((reports[0], reports[2]), (reports[1], reports[3])):   # one signature each
        compiled = [r for r in pair if r["misses"] > 0]
        assert len(compiled) == 1, [r["stderr"] for r in pair]
        loaded = next(r for r in pair if r is not compiled[0])
        assert loaded["misses"] == 0 and loaded["hits"] > 0
    final = child.run(env, source, kinds=("float64", "int64"))
    assert final["misses"] == 0 and final["result"] == pytest.approx(expected() * 2)
    assert not list(Path(reports[0]["folder"]).parents[1].glob(".staging-*"))


def _held_lock(folder: Path):
    """The compile lock of the kernels' folder ``folder``, taken by this process."""
    import fcntl

    folder.mkdir(parents=True, exist_ok=True)
    handle = open(folder / "compile.lock", "ab")
    fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return handle


def test_compile_waits_for_the_lock_then_compiles(child):
    """A process whose first compile finds the lock held says so on stderr and waits;
    released, it takes the lock and compiles (nothing was saved meanwhile)."""
    source = resources(child)
    cache = child.writable(child.base / "cache")
    env = child.env(child.writable(child.base / "home"), child.writable(child.base / "tmp"),
                    cache)
    lock = _held_lock(kernels_folder(cache, source))
    try:
        proc = child.start(env, source)
        first = proc.stderr.readline()   # blocks until the child is waiting (or fails)
        assert "another process is compiling the numerical core; waiting" in first, first
        assert proc.poll() is None, "the child went on while the lock was held"
    finally:
        lock.close()
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    report = json.loads(out.strip().splitlines()[-1])
    assert "it is done" in err and report["misses"] > 0
    assert report["result"] == pytest.approx(expected())


def test_compile_lock_wait_is_bounded(child):
    """A lock never released (a hung compiler) holds a process back at most
    ``$PARAFMU_COMPILE_WAIT`` seconds: it then compiles as well and says so."""
    source = resources(child)
    cache = child.writable(child.base / "cache")
    env = child.env(child.writable(child.base / "home"), child.writable(child.base / "tmp"),
                    cache)
    env["PARAFMU_COMPILE_WAIT"] = "0.5"
    lock = _held_lock(kernels_folder(cache, source))
    try:
        report = child.run(env, source)
    finally:
        lock.close()
    assert "waiting for it (at most 0.5 s)" in report["stderr"], report["stderr"]
    assert "compiling here too" in report["stderr"]
    assert report["misses"] > 0 and report["result"] == pytest.approx(expected())


def test_full_model_read_only_home_with_cache(child):
    """The measured failure: a read-only home holding the model's kernel cache
    (numba: "cannot cache function 'us1976': no locator available", raised when the
    kernels are decorated). The FMU's whole core is imported; to keep the test short
    only the atmosphere's kernels are compiled (the small package covers the rest)."""
    source = resources(child, full=True)
    home = child.writable(child.base / "home")
    env = child.env(home, child.writable(child.base / "tmp"))
    first = child.run(env, source, full=True)
    assert first["misses"] > 0 and under(first["folder"], home)
    child.readonly(home)
    second = child.run(env, source, full=True)
    assert second["misses"] == 0 and second["hits"] > 0, second
    assert second["folder"] == first["folder"]
    assert second["result"] == first["result"]
    assert second["result"][3] == pytest.approx(1.225, rel=1e-3)  # sea-level density
    assert second["stderr"] == "", "loaded: nothing compiled, nothing said"


HOST = r'''
import importlib.util, json, sys
from numba import njit
from numba.core import caching, config
impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
before = (list(impl._locator_classes), config.CACHE_DIR, config.CACHE_LOCATOR_CLASSES)
folder = sys.argv[1]
spec = importlib.util.spec_from_file_location(
    "mini", folder + "/__init__.py", submodule_search_locations=[folder])
package = importlib.util.module_from_spec(spec)
sys.modules["mini"] = package
spec.loader.exec_module(package)
import mini.kernels
sys.path.insert(0, sys.argv[2])
import host_module
after = (list(impl._locator_classes), config.CACHE_DIR, config.CACHE_LOCATOR_CLASSES)
print(json.dumps(dict(
    unchanged=before == after,
    host_cache=type(host_module.host_kernel._cache).__module__,
    host_locator=type(host_module.host_kernel._cache._impl.locator).__name__,
    ours=type(mini.kernels.total._cache).__qualname__)))
'''


def test_host_numba_is_left_alone(base):
    """Only the package's own kernels get its cache: numba's locator classes and
    configuration, and a host module's cached numba function, are as without it."""
    package = mini_package(base / "mini")
    host = base / "host"
    host.mkdir()
    (host / "host_module.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef host_kernel(x):\n"
        "    return x + 1\n")
    run = subprocess.run([sys.executable, "-c", HOST, str(package), str(host)],
                         capture_output=True, text=True, cwd=str(base),
                         env={**os.environ, "PARAFMU_NO_JIT": ""}, timeout=120)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    assert report["unchanged"], "numba's locator classes or configuration changed"
    assert report["host_cache"] == "numba.core.caching"
    assert report["host_locator"].lstrip("_") == "InTreeCacheLocator"
    assert report["ours"] == "_kernel_cache_class.<locals>.KernelCache"



#: Printed by both processes: the kernels each loaded from the cache (by module, name and
#: signature, the same in every copy: dispatchers and the C functions) and its misses.
LOADED = r'''
import json, sys
loaded, misses = set(), 0
for name, module in list(sys.modules.items()):
    if not name.startswith(PREFIX):
        continue
    for obj in vars(module).values():
        if hasattr(obj, "stats") and hasattr(obj, "py_func"):
            misses += sum(obj.stats.cache_misses.values())
            where = obj.py_func.__module__.rpartition(".")[2] + "." + obj.py_func.__qualname__
            loaded |= {f"{where}{sig}" for sig in obj.stats.cache_hits}
    for (fn, signature), cfunc in getattr(module, "_C_FUNCTIONS", {}).items():
        if cfunc.cache_hits:
            loaded.add(f"C {fn.__module__.rpartition('.')[2]}.{fn.__qualname__} {signature}")
report["loaded"], report["misses"] = sorted(loaded), misses
print(json.dumps(report))
'''

PACKAGE_FIRST = r'''
from parafmu.model import jit
jit.compile_core()   # what parafmu build does
PREFIX, report = "parafmu.model.", {}
''' + LOADED

FMU_SECOND = r'''
import sys, fmpy
r = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.01)
imported = sorted(m for m in sys.modules if m.startswith("parafmu."))
assert not imported, f"the package was imported: {imported}"
PREFIX, report = "_parafmu_core_", {"h": float(r["h"][-1])}
''' + LOADED


def session_core_cache(monkeypatch) -> Path:
    """The folder holding this test session's kernels of the whole core, complete: the
    package's compile_core run here first (it compiles what the cache lacks, or loads
    it; nothing when this process has run it already)."""
    from parafmu.model import jit

    monkeypatch.delenv("PARAFMU_LAZY_JIT", raising=False)
    jit.compile_core()
    folders = [jit._fallback_folder(False) if f is None else f for f in jit.cache_folders()]
    found = [f for f in folders if f is not None and list(f.glob("cstep._step*.nbi"))]
    assert found, f"no core kernels in {folders}"
    return found[0]


@pytest.mark.slow
def test_fmu_loads_what_the_package_compiles(fmu, tmp_path, monkeypatch):
    """The whole core, one cache for the package and the FMU's copy. A copy of this
    session's kernel folder, in a fresh cache root, is loaded by a process of the
    package running compile_core (as parafmu build): nothing compiled, nothing added,
    nothing said; the kernels it loads (by name and signature) are those compile_core
    compiles and saves on a cold cache. Then an fmpy process runs the FMU, which
    imports its own copy under its own name: it compiles nothing either (no cache miss,
    no file added, nothing said), and every kernel it loads is one of those: after
    parafmu build on a cold cache the FMU's first run compiles nothing. (The cache
    files are named and written apart from the copy's import name, model/jit.py, which
    test_another_copy_under_another_name_compiles_nothing and
    test_model_kernels_shared_by_the_package_and_the_fmu_copy check from a cold cache;
    compiling the whole core cold once more here would take minutes: a cold cache is
    compiled once, by the first kernel the test session calls.)"""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PARAFMU_LAZY_JIT")}
    env.update(PARAFMU_CACHE_DIR=str(tmp_path / "cache"), TMPDIR=str(tmp_path))
    source = session_core_cache(monkeypatch)
    kernels = tmp_path / "cache" / source.name
    shutil.copytree(source, kernels, ignore=shutil.ignore_patterns(".*"))
    files = {p.name: p.stat().st_mtime_ns for p in kernels.iterdir()}
    assert any(name.startswith("cstep._step") for name in files)   # the FMU's C step
    first = subprocess.run([sys.executable, "-c", PACKAGE_FIRST], capture_output=True,
                           text=True, timeout=1800, env=env, cwd=str(tmp_path))
    assert first.returncode == 0, first.stderr
    package = json.loads(first.stdout.strip().splitlines()[-1])
    assert "parafmu: compiling" not in first.stderr, first.stderr
    assert package["misses"] == 0, package
    assert any(name.startswith("C cstep._step ") for name in package["loaded"]), package
    assert {p.name: p.stat().st_mtime_ns for p in kernels.iterdir()} == files
    second = subprocess.run([sys.executable, "-c", FMU_SECOND, str(fmu)], capture_output=True,
                            text=True, timeout=600, env=env, cwd=str(tmp_path))
    assert second.returncode == 0, second.stderr
    report = json.loads(second.stdout.strip().splitlines()[-1])
    assert "parafmu: compiling" not in second.stderr, second.stderr
    assert report["misses"] == 0 and report["loaded"], report
    assert set(report["loaded"]) <= set(package["loaded"]), (
        sorted(set(report["loaded"]) - set(package["loaded"])))
    assert {p.name: p.stat().st_mtime_ns for p in kernels.iterdir()} == files
    # the default system released at rest at 1524 m (5,000 ft): after 1 s it has
    # fallen, less than in free fall (drag and the risers only hold the capsule back)
    assert 1524.0 - 0.5 * 9.80665 < report["h"] < 1524.0, report


MINI_PARAMETERS = '''\
class Parameters:
    """What compile_core builds its Simulator from."""
'''

MINI_SIMULATION = '''\
"""A simulation over the kernels, as compile_core runs the model\'s."""
import numpy as np

from .kernels import shares, total


class Simulator:
    def __init__(self, params):
        self.time = 0.0

    def step(self, h):
        xs = np.arange(6.0)
        shares(xs, np.empty(6))
        self.time += h

    def run(self, t, h):
        while self.time < t:
            self.step(h)
'''


def test_the_first_compile_says_it_compiles_the_core(child):
    """A cold cache without PARAFMU_LAZY_JIT: the first kernel called compiles the core
    first (compile_core: its Simulator's paths), announced once with the estimate, and
    its end; the next process loads it all, silently."""
    package = child.writable(mini_package(child.base / "pkg"))
    (package / "parameters.py").write_text(MINI_PARAMETERS)
    (package / "simulation.py").write_text(MINI_SIMULATION)
    env = child.env(child.writable(child.base / "home"), child.writable(child.base / "tmp"))
    del env["PARAFMU_LAZY_JIT"]
    first = child.run(env, package, fmu=False)
    assert first["misses"] > 0 and first["result"] == pytest.approx(expected())
    lines = first["stderr"].splitlines()
    assert len(lines) == 2, first["stderr"]
    assert lines[0].startswith("parafmu: compiling the numerical core (first run, about ")
    assert lines[1].startswith("parafmu: ... done in ")
    second = child.run(env, package, fmu=False)
    assert second["misses"] == 0 and second["hits"] > 0, second
    assert second["stderr"] == "" and second["result"] == first["result"]
