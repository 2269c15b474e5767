"""``python -m pa_osc`` runs the ``pa-osc`` command."""

import sys

from pa_osc.cli import main

sys.exit(main())
