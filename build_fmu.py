#!/usr/bin/env python3
"""Build the CapsuleParachutes FMU: ``python build_fmu.py [--chutes N] [--out DIR]``.

Writes ``DIR/CapsuleParachutes.fmu`` (default N = 2, DIR = ``dist``). Same as
``parafmu build``.
"""

import sys

from parafmu.app.cli import main

if __name__ == "__main__":
    sys.exit(main(["build", *sys.argv[1:]]))
