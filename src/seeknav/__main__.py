"""``python -m seeknav`` is the ``seeknav`` command."""

import sys

from seeknav.cli.main import main

sys.exit(main())
