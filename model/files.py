"""Files and folders a user reads, written whole or not at all, with the modes the
user's umask gives.

A file or folder written to a temporary name and renamed is never seen half written;
but ``tempfile`` makes its temporaries private (files 0600, folders 0700, whatever the
umask), and a rename keeps that. The helpers here create the temporary in the target's
folder, give it the mode an ordinary ``open`` or ``mkdir`` would (0666 or 0777 less the
umask), and only then rename it into place.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


def umask() -> int:
    """The process's umask, read without changing it where the system allows.

    Linux shows it in ``/proc/self/status``; elsewhere it is read by setting it and
    setting it back (to 0o077 meanwhile, so that a file another thread creates in
    between is at worst more private, never less).
    """
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a new file: 0666 less the umask."""
    return 0o666 & ~umask()


def folder_mode() -> int:
    """The mode of a new folder: 0777 less the umask."""
    return 0o777 & ~umask()


@contextlib.contextmanager
def atomic_file(path, mode: str = "w", **open_args):
    """Open a temporary file beside ``path`` to write; on leaving the block without an
    exception it gets :func:`file_mode` and replaces ``path``; on an exception it is
    removed and ``path`` is left as it was.

    ``mode`` is ``"w"`` or ``"wb"``; ``open_args`` go to :func:`open` (``newline``,
    ``encoding``).
    """
    target = Path(path)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with open(fd, mode, **open_args) as out:
            os.fchmod(out.fileno(), file_mode())
            yield out
        os.replace(name, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name)
        raise


@contextlib.contextmanager
def atomic_folder(path):
    """A temporary folder beside ``path`` to fill; on leaving the block without an
    exception it gets :func:`folder_mode` and takes the place of ``path`` (an earlier
    folder there is removed); on an exception it is removed and ``path`` is left as it
    was. Yields the temporary folder's Path."""
    target = Path(path)
    stage = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"))
    try:
        yield stage
        stage.chmod(folder_mode())
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(stage, target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
