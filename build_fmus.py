#!/usr/bin/env python3
"""Build gyrobot's four FMUs into build/fmus/ (``--out DIR``, ``--only NAME``, ``--force``).

The work is done by :mod:`fmus.builder.build`, which the orchestrator also calls to build on
demand; see its docstring for the steps.
"""

import sys

from fmus.builder.build import main

if __name__ == "__main__":
    sys.exit(main())
