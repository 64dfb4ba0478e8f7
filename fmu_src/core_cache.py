"""Where the FMU's copy of the model package lives between runs.

The FMU carries the model package in ``resources/parafmu_core``; a tool extracts the FMU
afresh (often into a new temporary folder) for each run. :func:`stable_copy` copies the
package once into a per-user cache folder named by the sources' hash, where Python's
bytecode of the copy is kept for the next run. The compiled kernels are not kept
beside the copy: ``jit.py`` keeps them in ``cache_root()/kernels-<hash16>``, keyed by
the kernels' sources only and shared with the installed package (what one compiled,
the other loads).

Standard library only, and no import of the parafmu package: the FMU loads this file by
its path from its ``resources`` folder.

Fallbacks, in order (none raises):

1. ``cache_root()/fmu-core-<hash16>/parafmu_core`` when it exists with the same sources,
   even read-only;
2. a new copy there when the cache root can be written;
3. the same in this user's temporary folder ``<tmp>/parafmu-<uid>`` (mode 0700) when the
   cache root cannot be written (read-only home or ``$PARAFMU_CACHE_DIR``);
4. ``source`` itself.

A copy is made in a staging folder and renamed into place: two processes copying at
once both end up with one complete copy (the loser of the rename discards its own).
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
import uuid
from pathlib import Path

CORE_FOLDER = "parafmu_core"


def cache_root() -> Path:
    """``$PARAFMU_CACHE_DIR``, else ``$XDG_CACHE_HOME/parafmu``, else ``~/.cache/parafmu``."""
    if os.environ.get("PARAFMU_CACHE_DIR"):
        return Path(os.environ["PARAFMU_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "parafmu"


def private_temp_root(create: bool = True) -> Path | None:
    """This user's own temporary folder ``<tmp>/parafmu-<uid>`` (mode 0700), or None.

    None also when that path is not a folder of this user that only they can write
    (code is imported from it: a folder another user could write into is never used).
    """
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


def _source_files(source: Path) -> list[Path]:
    """The files of the package folder, relative to it (no ``__pycache__``)."""
    return sorted(path.relative_to(source) for path in source.rglob("*")
                  if path.is_file() and "__pycache__" not in path.relative_to(source).parts)


def _same_sources(target: Path, source: Path) -> bool:
    """Whether ``target`` holds every file of ``source`` with the same content."""
    try:
        if not (target / "__init__.py").is_file():
            return False
        for rel in _source_files(source):
            if (target / rel).read_bytes() != (source / rel).read_bytes():
                return False
        return True
    except OSError:
        return False


def _user_writable(folder: Path) -> None:
    """Make the copy's folders and files writable by their owner (``__pycache__``)."""
    for path in [folder, *folder.rglob("*")]:
        mode = path.stat().st_mode
        extra = stat.S_IRWXU if path.is_dir() else stat.S_IRUSR | stat.S_IWUSR
        if mode & extra != extra:
            path.chmod(mode | extra)


def _copy_into(root: Path, name: str, source: Path) -> Path | None:
    """``root/name/parafmu_core``: existing with the same sources, or copied now; or None."""
    target = root / name / CORE_FOLDER
    if target.is_dir():
        return target if _same_sources(target, source) else None
    staging = root / f".staging-{uuid.uuid4().hex}"
    try:
        root.mkdir(parents=True, exist_ok=True)
        staging.mkdir()  # mode 0777 less the umask, as any folder of this user
        shutil.copytree(source, staging / CORE_FOLDER)
        _user_writable(staging / CORE_FOLDER)
        try:
            os.replace(staging, target.parent)
        except OSError:  # another process placed its copy first: use that one
            pass
    except OSError:
        return None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target if target.is_dir() and _same_sources(target, source) else None


def stable_copy(source: Path, digest: str) -> Path:
    """The package folder to import: its copy in the per-user cache, or ``source``.

    ``digest`` is the hash of the sources (the FMU build's ``core_sha256``); its first
    16 digits name the copy. See the module's documentation for the fallbacks.
    """
    source = Path(source)
    name = f"fmu-core-{digest[:16]}"
    try:
        primary = cache_root()
    except (OSError, RuntimeError):  # no home folder to expand "~" with
        primary = None
    if primary is not None:
        found = _copy_into(primary, name, source)
        if found is not None:
            return found
    fallback = private_temp_root(create=True)
    if fallback is not None:
        found = _copy_into(fallback, name, source)
        if found is not None:
            return found
    return source
