"""The just-in-time compiler of the numerical core, with a pure-Python fallback.

The core's kernels are plain Python functions decorated with :func:`kernel` (compiled
on their own, callable from Python) or :func:`inline` (small kernels, inlined into
their callers: a call passing arrays costs more than they do). With numba installed
they are compiled and cached on disk in ``__pycache__`` beside the sources; without
it, or with ``PARAFMU_NO_JIT=1``, they run as ordinary Python: same equations, slower.

numba's cache checks only the file of the cached function, not the files of the
kernels it inlines; so a cached kernel is valid only for the sources it was compiled
from, all of them: the hash of this package's ``*.py`` files is the stamp of every
cache index (a stale index, even a read-only one, is never used), and a writable
``__pycache__`` is emptied of stale kernels (that hash is kept beside them).

The cache is this package's own, set on each of its kernels (numba's configuration,
its locator classes and the host process's other numba functions are left alone).
A kernel is looked for, in this order, in ``$NUMBA_CACHE_DIR`` (when set), in
``__pycache__`` beside the sources, and in this user's temporary folder
``<tmp>/parafmu-<uid>/kernels-<hash16>/<package>`` (keyed by the sources' hash, so
that a package extracted afresh into a new folder reuses it); it is saved in the first
of these that is writable. A read-only ``__pycache__`` is read, never written; when
nothing is writable the kernels are compiled without being cached. A cache that
cannot be read or written never fails a kernel: it is compiled instead. Index and
data files are written to a temporary name and renamed, each data file named after
its key, the index written last: processes compiling at once cannot corrupt them.
"""

import hashlib
import inspect
import os
import stat
import sys
import tempfile
from pathlib import Path


_HERE = Path(__file__).parent
#: The package's import name: part of the temporary folder's name, because a cached
#: kernel refers to its module by name (numba imports it when loading the kernel).
_PACKAGE = __name__.rpartition(".")[0] or __name__
_STAMP_FILE = "parafmu-sources.sha256"


def _sources_digest() -> str:
    """sha256 of this package's ``*.py`` files (the FMU build's ``core_sha256``)."""
    digest = hashlib.sha256()
    for path in sorted(_HERE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


_DIGEST = _sources_digest()


def _drop_stale_cache() -> None:
    """Delete the kernels of other sources from a writable ``__pycache__``.

    Only housekeeping: a stale index is ignored anyway (its stamp differs)."""
    cache = _HERE / "__pycache__"
    stamp = cache / _STAMP_FILE
    try:
        if stamp.exists() and stamp.read_text() == _DIGEST:
            return
        cache.mkdir(exist_ok=True)
        for stale in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            stale.unlink(missing_ok=True)
        partial = cache / f"{_STAMP_FILE}.{os.getpid()}.tmp"
        partial.write_text(_DIGEST)
        os.replace(partial, stamp)
    except OSError:  # read-only: nothing to clean there
        pass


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


def _fallback_folder(create: bool):
    """The kernels' folder in this user's temporary folder, or None."""
    root = _private_temp_root(create)
    return None if root is None else root / f"kernels-{_DIGEST[:16]}" / _PACKAGE


_WRITABLE: dict = {}


def _writable(folder: Path) -> bool:
    """Whether files can be created in ``folder`` (created if missing); remembered."""
    key = str(folder)
    if key not in _WRITABLE:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()
            _WRITABLE[key] = True
        except OSError:
            _WRITABLE[key] = False
    return _WRITABLE[key]


_CACHE_CLASS = []


def _kernel_cache_class():
    """numba's per-function cache, with this package's folders (built once, lazily)."""
    if _CACHE_CLASS:
        return _CACHE_CLASS[0]
    from numba.core import caching, config

    class KernelLocator(caching._CacheLocator):
        """The folders of a kernel of this package; its stamp: the package's hash."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self.folders = [Path(py_file).parent / "__pycache__", None]  # None: temp folder
            if config.CACHE_DIR:
                self.folders.insert(0, Path(config.CACHE_DIR)
                                    / self.get_suitable_cache_subpath(py_file))

        def ensure_cache_path(self):
            """Nothing to prepare: :class:`KernelFiles` picks a writable folder."""

        def get_cache_path(self):
            return str(self.folders[0])

        def get_source_stamp(self):
            return _DIGEST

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
            # The module's full name, not numba's file name: a kernel cached under one
            # import name of the package is not loaded under another (loading it would
            # import the module of that name).
            module = (getattr(py_func, "__module__", None)
                      or os.path.splitext(os.path.basename(source))[0])
            self._filename_base = self.get_filename_base(
                f"{module}.{qualname}", getattr(sys, "abiflags", ""))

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
                except Exception:  # unreadable, or compiled under another module name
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
                                           self._impl.filename_base, _DIGEST)

        @property
        def cache_path(self):
            """The folder the kernel was last loaded from or saved to (else the first)."""
            return str(self._cache_file.used or self._cache_path)

        def load_overload(self, sig, target_context):
            try:
                return super().load_overload(sig, target_context)
            except Exception:  # a broken cache entry: compiled instead
                return None

        def save_overload(self, sig, data):
            try:
                super().save_overload(sig, data)
            except Exception:  # not cached: the kernel is compiled all the same
                pass

    _CACHE_CLASS.append(KernelCache)
    return KernelCache


def _with_cache(dispatcher):
    """Give a numba dispatcher of this package its on-disk cache; never raises."""
    try:
        dispatcher._cache = _kernel_cache_class()(dispatcher.py_func)
    except Exception:  # a numba whose caching internals differ: its own cache, if it can
        try:
            dispatcher.enable_caching()
        except Exception:  # e.g. "no locator available": not cached
            pass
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

    _drop_stale_cache()

    def kernel(fn):
        """Compile ``fn`` with numba (no Python objects, cached)."""
        return _njit(cache=True, nogil=True, error_model="numpy")(fn)

    def inline(fn):
        """Compile ``fn`` to be inlined into the kernels that call it."""
        return _njit(cache=True, nogil=True, inline="always", error_model="numpy")(fn)

    JIT = True
except ImportError:  # pragma: no cover
    def kernel(fn):
        """No compiler available: run ``fn`` as plain Python."""
        return fn

    inline = kernel
    JIT = False


def c_function(signature):
    """Compile ``fn`` as a C function (a numba ``cfunc`` of ``signature``), cached on
    disk like the kernels; needs numba (``JIT``)."""
    def decorate(fn):
        from numba.core import sigutils
        from numba.core.ccallback import CFunc

        compiled = CFunc(fn, sigutils.normalize_signature(signature), locals={},
                         options={"error_model": "numpy"})
        try:
            compiled._cache = _kernel_cache_class()(fn)
        except Exception:  # a numba whose caching internals differ: not cached
            pass
        compiled.compile()
        return compiled
    return decorate
