"""The symbol versions a shared library needs, read from its ELF file.

A library built against a recent glibc records which versions of glibc's symbols it
binds to (``GLIBC_2.34`` …) in its ``.gnu.version_r`` section; the dynamic loader
refuses to load it where the C library lacks one ("version `GLIBC_2.34' not found").
:func:`glibc_required` gives the newest such version, that is the oldest glibc the
library loads on. The same figures as ``objdump -T`` / ``readelf -V``, without binutils.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

SHT_GNU_VERNEED = 0x6FFFFFFE


def _version_key(name: str) -> tuple[int, ...]:
    return tuple(int(part) for part in name.split("_", 1)[1].split("."))


def needed_versions(path) -> dict[str, list[str]]:
    """Library file name → the symbol versions needed from it (``{"libc.so.6":
    ["GLIBC_2.2.5"]}``); empty for a file with no version needs. Raises ValueError for a
    file that is not ELF."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF":
        raise ValueError(f"{path}: not an ELF file")
    wide = data[4] == 2
    end = "<" if data[5] == 1 else ">"
    if wide:
        shoff, = struct.unpack_from(end + "Q", data, 0x28)
        shentsize, shnum = struct.unpack_from(end + "HH", data, 0x3A)
        section = end + "IIQQQQIIQQ"
    else:
        shoff, = struct.unpack_from(end + "I", data, 0x20)
        shentsize, shnum = struct.unpack_from(end + "HH", data, 0x2E)
        section = end + "IIIIIIIIII"
    sections = [struct.unpack_from(section, data, shoff + k * shentsize) for k in range(shnum)]
    needs: dict[str, list[str]] = {}
    for _, kind, _, _, offset, _, link, count, _, _ in sections:
        if kind != SHT_GNU_VERNEED:
            continue
        strings = sections[link][4]

        def name(at):
            start = strings + at
            return data[start:data.index(b"\0", start)].decode()

        entry = offset
        for _ in range(count):
            _, n_aux, file, aux, following = struct.unpack_from(end + "HHIII", data, entry)
            versions = needs.setdefault(name(file), [])
            at = entry + aux
            for _ in range(n_aux):
                _, _, _, version, next_aux = struct.unpack_from(end + "IHHII", data, at)
                versions.append(name(version))
                at += next_aux
            entry += following
    return needs


def glibc_required(path) -> str | None:
    """The newest ``GLIBC_x.y[.z]`` version the library needs (the oldest glibc it loads
    on), or None when it needs none."""
    versions = [v for needed in needed_versions(path).values() for v in needed
                if re.fullmatch(r"GLIBC_\d+(\.\d+)*", v)]
    return max(versions, key=_version_key) if versions else None
