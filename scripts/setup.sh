#!/usr/bin/env bash
# Set up this clone for parafmu: Debian's system packages when missing, then .venv.
#
#   gcc       compiles the FMU's binary (parafmu build; $CC, cc or gcc)
#   libtbb12  the Ecos co-simulation engine (the tests' masters) needs it
#
# Both are installed with apt-get only when missing (as root, or through sudo). Then
# .venv is made with python3 (or $PYTHON) and parafmu is installed into it, editable,
# with its test extras. Safe to run again: an existing .venv is reused and updated.
set -euo pipefail
cd "$(dirname "$0")/.."

missing=()
dpkg -s libtbb12 >/dev/null 2>&1 || missing+=(libtbb12)
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || missing+=(gcc)
if ((${#missing[@]})); then
    sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null 2>&1 || {
            echo "scripts/setup.sh: ${missing[*]} missing: run as root, or install them" >&2
            exit 1
        }
        sudo=(sudo)
    fi
    "${sudo[@]}" apt-get update -qq
    "${sudo[@]}" apt-get install -y -qq "${missing[@]}"
fi

"${PYTHON:-python3}" -m venv .venv
.venv/bin/pip install -q -e '.[test]'
