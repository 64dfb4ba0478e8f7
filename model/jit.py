"""The just-in-time compiler of the numerical core, with a pure-Python fallback.

The core's kernels are plain Python functions decorated with :func:`kernel` (compiled
on their own, callable from Python and from other kernels) or :func:`inline` (small
helpers, inlined into the kernel that calls them at numba's IR level). With numba
installed they are compiled and cached on disk; without it, or with
``PARAFMU_NO_JIT=1``, they run as ordinary Python: same equations, slower.

**Each body compiled once.** numba types an inlined function's body again at every
call site, and a kernel again for every distinct tuple of argument types, a constant
argument being a type of its own. So the model's few large bodies are kernels, each
compiled for one signature: the loads, tensions and accelerations
(:func:`.dynamics.evaluate_row`), the outputs (:func:`.outputs.write_outputs`), the RK4
stages (:func:`.integrator._rk4`) and the step (:func:`.integrator.step_into`); every
caller, the FMU's C step included, calls them with the same array types and a variable
row (:func:`variable`), never a constant. Only small helpers are inlined. A cold
compile of the core took 224 s of CPU when the large bodies were inlined into each of
their callers, 42 s since (``benchmarks/compile_profile.py`` prints each kernel's
time and signatures); a step costs about 0.1 us more for the calls (about 1 us).

**One cache, keyed by the kernels' sources.** numba's cache checks only the file of
the cached function, not the files of the kernels it inlines; so a cached kernel is
valid only for all the sources it was compiled from. Those are the *kernel sources*
(:func:`kernel_sources`): the package's modules that import from ``.jit``, and every
module of the package they import, transitively (read from their ``import``
statements, not listed by hand). Their hash (:data:`KERNEL_DIGEST`) is the stamp of
every cache index and names the cache folder ``kernels-<hash16>``; a module outside
them (``cases.py``, ``units.py``, ``simulation.py`` …) can change without any kernel
being compiled again.

The FMU carries its own copy of the package, imported under another name
(``_parafmu_core_<hash>``); its kernels are the same when its kernel sources are, and
it shares this cache with the installed package: a kernel's files are named by its
module's last name and its qualified name (``dynamics.rhs_kernel-275.py311.nbi``), not
by the package's import name, and the one thing numba's cache data names a module
by (the kernel's environment, that module's globals, and its descriptor, whose module
numba imports to make the kernel callable) is given the loading copy's own module.
What one copy compiled the other loads without compiling, or importing the other.

A kernel is looked for, in this order, in ``$NUMBA_CACHE_DIR/parafmu`` (when set), in
``$PARAFMU_CACHE_DIR``, else ``$XDG_CACHE_HOME/parafmu``, else ``~/.cache/parafmu``
(the cache root, as ``fmu_src/core_cache.py``'s), and in this user's temporary folder
``<tmp>/parafmu-<uid>`` (mode 0700), each in its ``kernels-<hash16>`` folder; it is
saved in the first of these that is writable. A read-only folder is read, never
written; when nothing is writable the kernels are compiled without being cached. A
cache that cannot be read or written never fails a kernel: it is compiled instead.
Index and data files are written to a temporary name and renamed, each data file
named after its key, the index written last: processes compiling at once cannot
corrupt them.

**Compiling says so.** The first compile in a process compiles the whole core first
(:func:`compile_core`: a short simulation through every kernel and the FMU's C step),
so that a cold cache costs one wait, announced on stderr::

    parafmu: compiling the numerical core (first run, about 75 s)...
    parafmu: ... done in 41.2 s

Nothing is printed when everything is loaded from the cache. **Processes starting
together compile once**: the outermost compile of a process holds a lock on its kernels'
folder (``compile.lock``, :func:`_compile_lock`); another process reaching its own first
compile meanwhile waits (saying so after 2 s; at most :data:`WAIT_LIMIT`), then loads the kernels
the first one saved::

    parafmu: another process is compiling the numerical core; waiting for it (at most 900 s)...
    parafmu: ... it is done (38.2 s): loading its kernels

With
``PARAFMU_LAZY_JIT=1`` each kernel is compiled only when first called (each compile
announced on its own): a process using a few kernels waits only for those.

A cache root keeps the kernels of the last :data:`KEEP_FOLDERS` versions of the
kernel sources (editing ``dynamics.py`` leaves no growing heap of old kernels).
"""

import ast
import contextlib
import hashlib
import inspect
import os
import stat
import sys
import tempfile
import time
from pathlib import Path


_HERE = Path(__file__).parent
#: The package's import name (``parafmu.model``, or the FMU copy's ``_parafmu_core_…``).
_PACKAGE = __name__.rpartition(".")[0] or __name__
#: How long compiling the whole core takes on a cold cache (74 s of CPU measured on a
#: 2-core machine with the rigid capsule's kernels, 48 s without them,
#: ``benchmarks/compile_profile.py``); only the estimate the message gives.
COLD_SECONDS = 75


def _relative_imports(path: Path) -> set:
    """The sibling modules ``path`` imports (``from .x import …``, ``from . import x``)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                names.add(node.module.split(".")[0])
            else:
                names.update(alias.name for alias in node.names)
    return names


def kernel_sources(folder: Path = _HERE) -> list:
    """The package's files its kernels are compiled from, sorted by name.

    Parameters
    ----------
    folder : Path
        The package's folder.

    Returns
    -------
    list of Path
        ``jit.py``, the modules that import from it, and the modules of the package
        those import, transitively.
    """
    modules = {path.stem: path for path in folder.glob("*.py")}
    imports = {name: _relative_imports(path) & modules.keys() for name, path in modules.items()}
    wanted = {"jit"} | {name for name, used in imports.items() if "jit" in used}
    pending = list(wanted)
    while pending:
        for name in imports[pending.pop()] - wanted:
            wanted.add(name)
            pending.append(name)
    return sorted(modules[name] for name in wanted)


def sources_digest(files) -> str:
    """sha256 over the names and contents of ``files``."""
    digest = hashlib.sha256()
    for path in sorted(files, key=lambda p: p.name):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


#: The stamp of the kernels' cache: the hash of :func:`kernel_sources`.
KERNEL_DIGEST = sources_digest(kernel_sources())
_FOLDER = f"kernels-{KERNEL_DIGEST[:16]}"


def cache_root() -> Path:
    """``$PARAFMU_CACHE_DIR``, else ``$XDG_CACHE_HOME/parafmu``, else ``~/.cache/parafmu``.

    The same as ``fmu_src/core_cache.py``'s (which cannot import this package)."""
    if os.environ.get("PARAFMU_CACHE_DIR"):
        return Path(os.environ["PARAFMU_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "parafmu"


def _private_temp_root(create: bool):
    """This user's own folder ``<tmp>/parafmu-<uid>`` (mode 0700), or None.

    None also when it is not a folder of this user that only they can write (the
    cache holds pickles: a folder others could write into must not be read)."""
    uid = os.getuid() if hasattr(os, "getuid") else None  # Windows: %TEMP% is per-user
    try:
        root = Path(tempfile.gettempdir()) / ("parafmu" if uid is None else f"parafmu-{uid}")
        if create:
            root.mkdir(mode=0o700, exist_ok=True)
        info = os.lstat(root)
    except OSError:
        return None
    if not stat.S_ISDIR(info.st_mode):
        return None
    if uid is not None and (info.st_uid != uid or info.st_mode & 0o022):
        return None
    return root


def cache_folders() -> list:
    """The kernels' folders, in the order they are searched (see the module's text);
    None stands for the one in the temporary folder (found when it is used)."""
    folders = []
    if os.environ.get("NUMBA_CACHE_DIR"):
        folders.append(Path(os.environ["NUMBA_CACHE_DIR"]) / "parafmu" / _FOLDER)
    try:
        folders.append(cache_root() / _FOLDER)
    except (OSError, RuntimeError):  # no home folder to expand "~" with
        pass
    folders.append(None)
    return folders


def _fallback_folder(create: bool):
    """The kernels' folder in this user's temporary folder, or None."""
    root = _private_temp_root(create)
    return None if root is None else root / _FOLDER


_WRITABLE: dict = {}
#: How many kernel folders (of as many versions of the kernel sources) a cache root
#: keeps: creating one deletes the least recently written beyond these.
KEEP_FOLDERS = 4


def _writable(folder: Path) -> bool:
    """Whether files can be created in ``folder`` (created if missing); remembered."""
    key = str(folder)
    if key not in _WRITABLE:
        try:
            created = not folder.is_dir()
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()
            _WRITABLE[key] = True
            if created:
                _prune(folder.parent)
        except OSError:
            _WRITABLE[key] = False
    return _WRITABLE[key]


def _prune(root: Path) -> None:
    """Delete the kernel folders of ``root`` beyond the :data:`KEEP_FOLDERS` last
    written (kernels of sources edited since: only a cache, compiled again if needed)."""
    import shutil

    try:
        folders = sorted(root.glob("kernels-*"), key=lambda f: f.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in folders[KEEP_FOLDERS:]:
        shutil.rmtree(old, ignore_errors=True)


# -- what is compiling: the message on stderr ------------------------------------------

class _Progress:
    """The compiles of this process: nested sessions, a message at the first cache
    miss of the outermost one and at its end."""

    def __init__(self):
        self.depth = 0
        self.started = None   # when the outermost session's first miss happened
        self.core = "no"      # compile_core: "no", "running" or "done"

    def missed(self):
        """A kernel is about to be compiled (its cache had it not)."""
        if self.started is None:
            self.started = time.perf_counter()
            what = ("the numerical core (first run, about %d s)" % COLD_SECONDS
                    if self.core == "running" else "a kernel of the numerical core")
            _say(f"parafmu: compiling {what}...")

    @contextlib.contextmanager
    def session(self):
        """A compile (or cache load); the outermost one holds the compile lock."""
        with _compile_lock() if self.depth == 0 else contextlib.nullcontext():
            self.depth += 1
            try:
                yield
            finally:
                self.depth -= 1
                if self.depth == 0 and self.started is not None:
                    _say(f"parafmu: ... done in {time.perf_counter() - self.started:.1f} s")
                    self.started = None


def _say(message: str) -> None:
    """One line on stderr, at once (an FMU's host may buffer or lack stderr)."""
    try:
        print(message, file=sys.stderr, flush=True)
    except Exception:  # no usable stderr: compiling goes on silently
        pass


_PROGRESS = _Progress()

#: Longest wait [s] for another process compiling the same kernels
#: (``$PARAFMU_COMPILE_WAIT`` if set); then this one compiles as well (a process that
#: hangs must not hang every other).
WAIT_LIMIT = 900.0


def _wait_limit() -> float:
    try:
        limit = float(os.environ.get("PARAFMU_COMPILE_WAIT", WAIT_LIMIT))
    except ValueError:
        return WAIT_LIMIT
    return limit if limit >= 0.0 else WAIT_LIMIT
#: How often a waiting process tries the lock [s].
_POLL = 0.1
#: A wait for the lock shorter than this [s] (another process compiling one small
#: kernel) is not announced.
_QUIET = 2.0


def _lock_file():
    """The lock file of the first writable kernels' folder of the cache roots, open; or
    None: no writable root (the temporary folder is not made for a lock), or no
    ``fcntl`` (on Windows processes starting together each compile)."""
    try:
        import fcntl  # noqa: F401
    except ImportError:  # pragma: no cover - Windows
        return None
    for folder in cache_folders():
        if folder is not None and _writable(folder):
            try:
                return open(folder / "compile.lock", "ab")
            except OSError:
                continue
    return None


@contextlib.contextmanager
def _compile_lock():
    """Hold the kernels' folder's lock while compiling: processes starting together on
    an empty cache compile once, the first to take it; the others wait, then load
    what it saved (numba reads a kernel's index at each load). Released when the
    process ends, however it ends (an ``flock`` dies with its file)."""
    handle = _lock_file()
    if handle is None:
        yield
        return
    import fcntl

    try:
        limit, start, said = _wait_limit(), time.perf_counter(), False
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                if said:
                    _say(f"parafmu: ... it is done ({time.perf_counter() - start:.1f} s): "
                         "loading its kernels")
                break
            except OSError:
                waited = time.perf_counter() - start
                if not said and waited >= min(_QUIET, limit):   # a short wait goes unsaid
                    _say("parafmu: another process is compiling the numerical core; waiting "
                         f"for it (at most {limit:g} s)...")
                    said = True
                elif waited > limit:
                    _say(f"parafmu: ... still compiling after {waited:.0f} s: "
                         "compiling here too")
                    break
            time.sleep(_POLL)
        yield
    finally:
        handle.close()


def compile_core() -> None:
    """Compile (or load from the cache) every kernel of the core, once per process.

    Runs a default model for two steps through the Python paths (initial state,
    outputs, one step, a run, the right-hand side) and compiles the FMU's C step:
    the signatures the package and the FMU use. Called by the first compile of any
    kernel, and by ``parafmu build``. Never raises (a failure leaves each kernel to be
    compiled when it is called, as without it).
    """
    if not JIT or _PROGRESS.core != "no" or os.environ.get("PARAFMU_LAZY_JIT"):
        return
    _PROGRESS.core = "running"
    try:
        with _PROGRESS.session():
            _run_every_kernel()
    finally:
        _PROGRESS.core = "done"


def _run_every_kernel() -> None:
    """Each of the core's paths through its kernels, each on its own (one failing
    leaves the others compiled, and its kernels to be compiled when called)."""
    import importlib

    def sibling(name):
        return importlib.import_module(f"{_PACKAGE}.{name}")

    state = {}

    def simulator():
        state["sim"] = sibling("simulation").Simulator(sibling("parameters").Parameters())

    def steps():
        state["sim"].step(0.01)
        state["sim"].run(state["sim"].time + 0.02, 0.01)

    def right_hand_side():
        sim = state["sim"]
        sibling("dynamics").f(0.0, sim.x, sim.u, sim.params)

    def c_step():
        sibling("cstep").step_function()

    for path in (simulator, steps, right_hand_side, c_step):
        try:
            path()
        except Exception:  # e.g. a package without the core (the tests' small packages)
            pass


# -- the kernels' cache --------------------------------------------------------------

def _portable(env):
    """A kernel's environment as plain data, its module named within the package."""
    module = env.globals.get("__name__") or ""
    if module.startswith(_PACKAGE + "."):
        module = "." + module[len(_PACKAGE) + 1:]
    return ("parafmu-environment", module, list(env.consts), env.env_name)


def _local(saved):
    """The environment :func:`_portable` saved, over this copy's module of that name."""
    from numba.core.environment import _rebuild_env

    _, module, consts, env_name = saved
    if module.startswith("."):
        module = _PACKAGE + module
    return _rebuild_env(module, consts, env_name)


#: Where :meth:`CompileResult._reduce`'s payload holds the function's descriptor, its
#: environment and the referenced environments.
_FNDESC, _ENV, _REFERENCED_ENVS = 1, 2, 8

_CACHE_CLASS = []


def _kernel_cache_class():
    """numba's per-function cache, with this package's folders (built once, lazily)."""
    if _CACHE_CLASS:
        return _CACHE_CLASS[0]
    from numba.core import caching

    class KernelLocator(caching._CacheLocator):
        """The folders of a kernel of this package; its stamp: the kernels' hash."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self.folders = cache_folders()

        def ensure_cache_path(self):
            """Nothing to prepare: :class:`KernelFiles` picks a writable folder."""

        def get_cache_path(self):
            return str(next((f for f in self.folders if f is not None), ""))

        def get_source_stamp(self):
            return KERNEL_DIGEST

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            return cls(py_func, py_file)

    class KernelCacheImpl(caching.CompileResultCacheImpl):
        def __init__(self, py_func):
            # CacheImpl.__init__ without its search of numba's locator classes (nor of
            # $NUMBA_CACHE_LOCATOR_CLASSES): the locator is this package's, always.
            self._lineno = py_func.__code__.co_firstlineno
            source = inspect.getfile(py_func)
            self._locator = KernelLocator(py_func, source)
            qualname = getattr(py_func, "__qualname__", py_func.__name__)
            # The module's last name, not the package's import name: the installed
            # package and the FMU's copy share the files (see the module's text).
            module = (getattr(py_func, "__module__", None) or "").rpartition(".")[2]
            module = module or os.path.splitext(os.path.basename(source))[0]
            self._filename_base = self.get_filename_base(
                f"{module}.{qualname}", getattr(sys, "abiflags", ""))

        def reduce(self, cres):
            payload = list(super().reduce(cres))
            payload[_ENV] = _portable(payload[_ENV])
            payload[_REFERENCED_ENVS] = tuple(_portable(e) for e in payload[_REFERENCED_ENVS])
            return tuple(payload)

        def rebuild(self, target_context, payload):
            payload = list(payload)
            # the function's module, which numba imports to make the kernel callable:
            # this copy's module of that name, not the compiling copy's
            fndesc = payload[_FNDESC]
            fndesc.modname = f"{_PACKAGE}.{fndesc.modname.rpartition('.')[2]}"
            payload[_ENV] = _local(payload[_ENV])
            payload[_REFERENCED_ENVS] = tuple(_local(e) for e in payload[_REFERENCED_ENVS])
            return super().rebuild(target_context, tuple(payload))

    class IndexDataFile(caching.IndexDataCacheFile):
        """numba's index and data files, the data file named by its key and saved first.

        numba numbers the data files in the order of its index: two processes saving
        different signatures at once could then write the same file, and an index could
        name data it has not (yet) got. Here an index only names complete data files of
        its own key; a concurrent save can at worst lose an index entry (compiled again
        next time)."""

        def save(self, key, data):
            tag = hashlib.sha256(repr(key).encode()).hexdigest()[:16]
            name = f"{self._index_name[:-len('.nbi')]}.{tag}.nbc"
            self._save_data(name, data)
            try:
                overloads = self._load_index()
            except Exception:  # unreadable index: replaced
                overloads = {}
            overloads[key] = name
            self._save_index(overloads)

    class KernelFiles:
        """The cache files of one kernel over its folders: read from the first that holds
        the kernel, saved to the first writable one."""

        def __init__(self, folders, filename_base, stamp):
            self._folders = folders
            self._base = filename_base
            self._stamp = stamp
            self.used = None

        def _candidates(self, create):
            for folder in self._folders:
                folder = _fallback_folder(create) if folder is None else folder
                if folder is not None:
                    yield folder

        def _file(self, folder):
            return IndexDataFile(str(folder), self._base, self._stamp)

        def load(self, key):
            for folder in self._candidates(create=False):
                try:
                    data = self._file(folder).load(key)
                except Exception:  # unreadable
                    data = None
                if data is not None:
                    self.used = folder
                    return data
            return None

        def save(self, key, data):
            for folder in self._candidates(create=True):
                if not _writable(folder):
                    continue
                try:
                    self._file(folder).save(key, data)
                except OSError:
                    _WRITABLE[str(folder)] = False
                    continue
                self.used = folder
                return

        def flush(self):
            for folder in self._candidates(create=False):
                if _writable(folder):
                    try:
                        self._file(folder).flush()
                    except OSError:
                        pass

    class KernelCache(caching.FunctionCache):
        """numba's function cache over :class:`KernelFiles`; it never raises."""

        _impl_class = KernelCacheImpl

        def __init__(self, py_func):
            super().__init__(py_func)
            self._cache_file = KernelFiles(self._impl.locator.folders,
                                           self._impl.filename_base, KERNEL_DIGEST)

        @property
        def cache_path(self):
            """The folder the kernel was last loaded from or saved to (else the first)."""
            return str(self._cache_file.used or self._cache_path)

        def load_overload(self, sig, target_context):
            try:
                loaded = super().load_overload(sig, target_context)
            except Exception:  # a broken cache entry: compiled instead
                loaded = None
            if loaded is None:
                _PROGRESS.missed()
            return loaded

        def save_overload(self, sig, data):
            try:
                super().save_overload(sig, data)
            except Exception:  # not cached: the kernel is compiled all the same
                pass

    _CACHE_CLASS.append(KernelCache)
    return KernelCache


def _with_cache(dispatcher):
    """Give a numba dispatcher of this package its on-disk cache, and its first
    compile the whole core's (:func:`compile_core`); never raises."""
    try:
        dispatcher._cache = _kernel_cache_class()(dispatcher.py_func)
    except Exception:  # a numba whose caching internals differ: its own cache, if it can
        try:
            dispatcher.enable_caching()
        except Exception:  # e.g. "no locator available": not cached
            pass
    compile_for_args = dispatcher._compile_for_args

    def compile_announced(*args, **kws):
        # called by numba's dispatcher when a call's types have no compiled version
        compile_core()
        with _PROGRESS.session():
            return compile_for_args(*args, **kws)

    dispatcher._compile_for_args = compile_announced
    return dispatcher


try:  # pragma: no cover - exercised by whichever branch the machine has
    if os.environ.get("PARAFMU_NO_JIT"):
        raise ImportError
    from numba import njit as _numba_njit

    def _njit(*, cache=False, **options):
        """numba's ``njit``; with ``cache=True``, this package's own cache (above)."""
        def decorate(fn):
            dispatcher = _numba_njit(**options)(fn)
            return _with_cache(dispatcher) if cache else dispatcher
        return decorate

    def kernel(fn):
        """Compile ``fn`` with numba (no Python objects, cached)."""
        return _njit(cache=True, nogil=True, error_model="numpy")(fn)

    def inline(fn):
        """Compile ``fn`` to be inlined into the kernels that call it."""
        return _njit(cache=True, nogil=True, inline="always", error_model="numpy")(fn)

    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def variable(typingctx, value):
        """``value`` as a variable, not a constant known to the compiler: numba compiles
        a kernel called with a constant argument (``evaluate_row(t, X, 0, …)``) once per
        constant; called with ``variable(0)`` it compiles it once for the type."""
        plain = _types.unliteral(value)

        def codegen(context, builder, signature, args):
            return context.cast(builder, args[0], signature.args[0], plain)
        return plain(value), codegen

    JIT = True
except ImportError:  # pragma: no cover
    def kernel(fn):
        """No compiler available: run ``fn`` as plain Python."""
        return fn

    def variable(value):
        """The value itself (no compiler: nothing is specialised)."""
        return value

    inline = kernel
    JIT = False


_C_FUNCTIONS: dict = {}


def c_function(signature):
    """Compile ``fn`` as a C function (a numba ``cfunc`` of ``signature``), cached on
    disk like the kernels; needs numba (``JIT``). One per function and signature in a
    process (the first also compiles the whole core, :func:`compile_core`)."""
    def decorate(fn):
        from numba.core import sigutils
        from numba.core.ccallback import CFunc

        compile_core()
        key = (fn, str(signature))
        if key not in _C_FUNCTIONS:
            compiled = CFunc(fn, sigutils.normalize_signature(signature), locals={},
                             options={"error_model": "numpy"})
            try:
                compiled._cache = _kernel_cache_class()(fn)
            except Exception:  # a numba whose caching internals differ: not cached
                pass
            with _PROGRESS.session():
                compiled.compile()
            _C_FUNCTIONS[key] = compiled
        return _C_FUNCTIONS[key]
    return decorate
