"""``python -m pa_osc.cli`` runs the ``pa-osc`` command, as ``python -m pa_osc`` does."""

import sys

from pa_osc.cli import main

sys.exit(main())
