"""``python -m orchestrator.cli``: the ``gyrobot`` command."""

import sys

from orchestrator.cli.main import main

sys.exit(main())
