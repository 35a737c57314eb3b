"""``python -m fmus.builder``: build gyrobot's FMUs (see :func:`fmus.builder.build.main`)."""

import sys

from fmus.builder.build import main

sys.exit(main())
