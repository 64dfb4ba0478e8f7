"""The just-in-time compiler of the numerical core, with a pure-Python fallback.

The core's kernels are plain Python functions decorated with :func:`kernel` (compiled
on their own, callable from Python) or :func:`inline` (small kernels, inlined into
their callers: a call passing arrays costs more than they do). With numba installed
they are compiled and cached on disk in ``__pycache__`` beside the sources; without
it, or with ``PARAFMU_NO_JIT=1``, they run as ordinary Python: same equations, slower.

numba's cache checks only the file of the cached function, not the files of the
kernels it inlines; so the cache is dropped whenever any source of this package
changes (a hash of all of them is kept beside the cache).
"""

import hashlib
import os
from pathlib import Path


def _drop_stale_cache() -> None:
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(here.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    cache = here / "__pycache__"
    stamp = cache / "parafmu-sources.sha256"
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        cache.mkdir(exist_ok=True)
        for stale in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            stale.unlink(missing_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:  # read-only install: numba then caches elsewhere, or not at all
        pass


try:  # pragma: no cover - exercised by whichever branch the machine has
    if os.environ.get("PARAFMU_NO_JIT"):
        raise ImportError
    from numba import njit as _njit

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
